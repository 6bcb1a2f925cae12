# cad2skill_bench(NAME LIBS...): bench/NAME.cc, linked to LIBS, with the source dir for configs.
function(cad2skill_bench name)
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE ${CAD2SKILL_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_definitions(${name} PRIVATE CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

cad2skill_bench(bench_drop cad2skill_pipeline)
cad2skill_bench(bench_render cad2skill_pipeline)
cad2skill_bench(bench_generate cad2skill_pipeline)
cad2skill_bench(bench_detect cad2skill_detect)
cad2skill_bench(bench_raster cad2skill_pipeline)
cad2skill_bench(bench_train cad2skill_train_export)
