cad2skill_library(cad2skill_assets
  SOURCES mesh_loader.cc import_guard.cc occt_import.cc primitives.cc builtin_objects.cc shapes.cc
  PUBLIC cad2skill_core
  PRIVATE assimp::assimp ${OCCT_LIBRARIES})
target_include_directories(cad2skill_assets SYSTEM PRIVATE ${OCCT_INCLUDE_DIR})

add_executable(make_builtin_objects tools/make_builtin_objects.cc)
target_link_libraries(make_builtin_objects PRIVATE cad2skill_assets)
add_executable(make_shapes tools/make_shapes.cc)
target_link_libraries(make_shapes PRIVATE cad2skill_assets CLI11::CLI11)

if(CAD2SKILL_TESTS)
  cad2skill_test(assets_test
    SOURCES test/mesh_loader_test.cc test/builtin_objects_test.cc test/shapes_test.cc
    LIBS cad2skill_assets assimp::assimp ${OCCT_TEST_LIBRARIES})
  target_include_directories(assets_test SYSTEM PRIVATE ${OCCT_INCLUDE_DIR})
endif()
