cad2skill_library(cad2skill_physics_drop
  SOURCES drop.cc convex_decomposition.cc
  PUBLIC cad2skill_scene
  PRIVATE ${BULLET_LIBRARIES} HACD)
target_include_directories(cad2skill_physics_drop SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS}
  ${BULLET_INCLUDE_DIRS}/HACD)
if(CAD2SKILL_TESTS)
  cad2skill_test(physics_drop_test SOURCES test/drop_test.cc LIBS cad2skill_physics_drop)
endif()
