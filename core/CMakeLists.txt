cad2skill_library(cad2skill_core
  SOURCES camera.cc child_process.cc config.cc distribution.cc image_check.cc io.cc log.cc parse.cc memory.cc mesh.cc parallel.cc rng.cc sha256.cc ziggurat.cc
    temp_files.cc yaml_text.cc file_names.cc
  PUBLIC Eigen3::Eigen fmt::fmt
  PRIVATE yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
if(CAD2SKILL_TESTS)
  cad2skill_test(core_test
    SOURCES test/config_test.cc test/rng_test.cc test/mesh_test.cc test/io_test.cc test/sha256_test.cc
      test/temp_files_test.cc test/yaml_text_test.cc test/file_names_test.cc test/parallel_test.cc
    LIBS cad2skill_core yaml-cpp)
endif()
