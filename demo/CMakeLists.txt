cad2skill_library(cad2skill_demo
  SOURCES demo_config.cc timeline.cc sensor.cc simulate.cc
  PUBLIC cad2skill_core cad2skill_scene cad2skill_physics_drop cad2skill_render
  PRIVATE cad2skill_assets cad2skill_annotate cad2skill_recording nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(demo_test SOURCES test/demo_test.cc
    LIBS cad2skill_demo cad2skill_recording cad2skill_assets cad2skill_render)
endif()
