cad2skill_library(cad2skill_pipeline
  SOURCES stage.cc pipeline.cc report.cc
  PUBLIC cad2skill_dataset nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads cad2skill_demo cad2skill_task cad2skill_detect cad2skill_assets)

if(CAD2SKILL_TESTS)
  cad2skill_test(pipeline_test SOURCES test/pipeline_test.cc LIBS cad2skill_pipeline)
endif()
