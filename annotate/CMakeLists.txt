cad2skill_library(cad2skill_annotate
  SOURCES obb.cc
  PUBLIC cad2skill_core)
if(CAD2SKILL_TESTS)
  cad2skill_test(annotate_test SOURCES test/obb_test.cc LIBS cad2skill_annotate cad2skill_render
    cad2skill_assets)
endif()
