add_executable(cad2skill main.cc flags.cc dataset_commands.cc detect_commands.cc imitation_commands.cc
  pipeline_commands.cc)
target_compile_options(cad2skill PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(cad2skill PRIVATE cad2skill_pipeline cad2skill_detect cad2skill_demo cad2skill_task cad2skill_recording CLI11::CLI11)
set_target_properties(cad2skill PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
