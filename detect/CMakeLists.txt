find_package(Protobuf REQUIRED)  # before ONNX: its config needs protobuf's targets
find_package(ONNX CONFIG REQUIRED)
find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs dnn videoio)

cad2skill_library(cad2skill_detect
  SOURCES obb_postprocess.cc onnx_builder.cc onnx_model.cc detector.cc metrics.cc dataset.cc
    plots.cc run.cc
  PUBLIC cad2skill_core ${OpenCV_LIBS}
  PRIVATE onnx onnx_proto yaml-cpp nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(detect_test
    SOURCES test/obb_postprocess_test.cc test/onnx_model_test.cc test/metrics_test.cc
      test/image_check_test.cc test/dataset_test.cc
    LIBS cad2skill_detect onnx_proto)
endif()
