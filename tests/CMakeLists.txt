find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)

# Repository checks: the layer graph, formatting, every config in configs/.
cad2skill_test(repo_test SOURCES repo/layering_test.cc repo/configs_test.cc
  LIBS cad2skill_pipeline cad2skill_demo)

find_program(CLANG_FORMAT NAMES clang-format clang-format-14)
if(CLANG_FORMAT)
  add_test(NAME format.clang_format
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh ${CLANG_FORMAT}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(format.clang_format PROPERTIES LABELS unit)
endif()

# End-to-end runs of the `cad2skill` binary.
cad2skill_test(e2e_test SOURCES e2e/cli_test.cc e2e/render_cli_test.cc e2e/denoise_quality_test.cc
  e2e/generate_cli_test.cc e2e/detect_cli_test.cc e2e/train_cli_test.cc e2e/demo_cli_test.cc e2e/imitate_cli_test.cc
  e2e/pipeline_cli_test.cc e2e/recording_cli_test.cc e2e/bad_input_sweep_test.cc
  LIBS cad2skill_pipeline cad2skill_detect cad2skill_recording opencv_core opencv_imgcodecs
    nlohmann_json::nlohmann_json LABEL e2e)
target_compile_definitions(e2e_test PRIVATE CAD2SKILL_BINARY="$<TARGET_FILE:cad2skill>")
add_dependencies(e2e_test cad2skill)

# Generation on a one-node Slurm cluster started by the test (slurm-wlm and munge from
# scripts/install-deps.sh); skipped (77) only when not run as root.
add_test(NAME e2e.slurm_generate
  COMMAND ${PROJECT_SOURCE_DIR}/tests/cluster/slurm_test.sh $<TARGET_FILE:cad2skill>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e.slurm_generate PROPERTIES LABELS e2e SKIP_RETURN_CODE 77 TIMEOUT 600)

# The textured sample part (OBJ + MTL + PNG, GLB) and a config that renders it.
add_executable(make_textured_part tools/make_textured_part.cc)
target_include_directories(make_textured_part PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(make_textured_part PRIVATE cad2skill_core opencv_core opencv_imgcodecs
  nlohmann_json::nlohmann_json)
