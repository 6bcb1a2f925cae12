find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)
cad2skill_library(cad2skill_train_export
  SOURCES yolo_dataset.cc
  PUBLIC cad2skill_annotate cad2skill_render cad2skill_core
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
if(CAD2SKILL_TESTS)
  cad2skill_test(train_export_test SOURCES test/yolo_dataset_test.cc
    LIBS cad2skill_train_export nlohmann_json::nlohmann_json)
endif()
