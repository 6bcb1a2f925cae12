# Fuzz targets (issue 21): the bodies in targets.cc; libFuzzer binaries in the clang `fuzz`
# preset (make fuzz; make test runs each briefly), and a corpus replay test in every build.
add_library(cad2skill_fuzz_targets STATIC targets.cc)
target_include_directories(cad2skill_fuzz_targets PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(cad2skill_fuzz_targets PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(cad2skill_fuzz_targets
  PUBLIC cad2skill_scene cad2skill_detect cad2skill_dmp cad2skill_task cad2skill_recording
  cad2skill_assets cad2skill_core)
if(CAD2SKILL_FUZZ)
  foreach(target config scene_json obb_line data_yaml ply image dmp_json bag task_json
      manifest_json onnx)
    add_executable(fuzz_${target} fuzz_main.cc)
    target_compile_definitions(fuzz_${target} PRIVATE CAD2SKILL_FUZZ_TARGET="${target}")
    target_link_libraries(fuzz_${target} PRIVATE cad2skill_fuzz_targets)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
elseif(CAD2SKILL_TESTS)
  cad2skill_test(fuzz_corpus_test SOURCES corpus_test.cc LIBS cad2skill_fuzz_targets)
endif()
