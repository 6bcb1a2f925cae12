find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(BZip2 REQUIRED)
find_library(LZ4_LIBRARY lz4 REQUIRED)
find_path(LZ4_INCLUDE_DIR lz4frame.h REQUIRED)
cad2skill_library(cad2skill_recording
  SOURCES recording.cc bag.cc realsense_bag.cc
  PUBLIC cad2skill_core
  PRIVATE opencv_core opencv_imgcodecs opencv_imgproc opencv_videoio nlohmann_json::nlohmann_json BZip2::BZip2 ${LZ4_LIBRARY})
if(CAD2SKILL_TESTS)
  cad2skill_test(recording_test SOURCES test/recording_test.cc
    LIBS cad2skill_recording opencv_core opencv_videoio)
  cad2skill_test(bag_test SOURCES test/bag_test.cc LIBS cad2skill_recording)
endif()
