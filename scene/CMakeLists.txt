cad2skill_library(cad2skill_scene
  SOURCES scene_config.cc scene_record.cc
  PUBLIC cad2skill_assets cad2skill_core
  PRIVATE nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(scene_test SOURCES test/scene_test.cc LIBS cad2skill_scene cad2skill_assets)
endif()
