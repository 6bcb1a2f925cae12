find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Torch CONFIG REQUIRED)

cad2skill_library(cad2skill_train_export
  SOURCES bop.cc yolo_dataset.cc train_data.cc trainer.cc pretrained.cc torch/yolo_net.cc torch/loss.cc
  PUBLIC cad2skill_annotate cad2skill_render cad2skill_detect cad2skill_core
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs torch)
# The shipped pretrained weights (assets/models/); $CAD2SKILL_MODELS_DIR overrides at run time.
set_source_files_properties(pretrained.cc PROPERTIES
  COMPILE_DEFINITIONS CAD2SKILL_MODELS_DIR="${PROJECT_SOURCE_DIR}/assets/models")
if(CAD2SKILL_TESTS)
  cad2skill_test(train_export_test SOURCES test/yolo_dataset_test.cc test/train_data_test.cc
    test/pretrained_test.cc
    LIBS cad2skill_train_export nlohmann_json::nlohmann_json)
  # Torch tests in their own binary: that translation unit is slow to compile.
  cad2skill_test(trainer_test SOURCES test/trainer_test.cc
    LIBS cad2skill_train_export torch ${OpenCV_LIBS})
endif()
