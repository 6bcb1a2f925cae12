find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs videoio)
cad2skill_library(cad2skill_recording
  SOURCES recording.cc
  PUBLIC cad2skill_core
  PRIVATE opencv_core opencv_imgcodecs opencv_imgproc opencv_videoio nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(recording_test SOURCES test/recording_test.cc
    LIBS cad2skill_recording opencv_core opencv_videoio)
endif()
