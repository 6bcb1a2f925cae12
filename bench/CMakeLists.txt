add_executable(bench_drop bench_drop.cc)
target_compile_options(bench_drop PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(bench_drop PRIVATE cad2skill_pipeline)
target_compile_definitions(bench_drop PRIVATE CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_render bench_render.cc)
target_compile_options(bench_render PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(bench_render PRIVATE cad2skill_pipeline)
target_compile_definitions(bench_render PRIVATE CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_generate bench_generate.cc)
target_compile_options(bench_generate PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(bench_generate PRIVATE cad2skill_pipeline)
target_compile_definitions(bench_generate PRIVATE CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_detect bench_detect.cc)
target_compile_options(bench_detect PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(bench_detect PRIVATE cad2skill_detect)

add_executable(bench_raster bench_raster.cc)
target_compile_options(bench_raster PRIVATE ${CAD2SKILL_WARNINGS})
target_link_libraries(bench_raster PRIVATE cad2skill_pipeline)
target_compile_definitions(bench_raster PRIVATE CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
