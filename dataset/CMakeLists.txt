cad2skill_library(cad2skill_dataset
  SOURCES project_config.cc drop_scenes.cc render_scenes.cc generate.cc
  PUBLIC cad2skill_physics_drop cad2skill_render cad2skill_train_export cad2skill_scene
    nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads)

if(CAD2SKILL_TESTS)
  cad2skill_test(dataset_test SOURCES test/dataset_test.cc LIBS cad2skill_dataset)
endif()
