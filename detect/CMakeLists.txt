cad2skill_library(cad2skill_detect
  SOURCES obb_postprocess.cc
  PUBLIC cad2skill_core)
if(CAD2SKILL_TESTS)
  cad2skill_test(detect_test SOURCES test/obb_postprocess_test.cc LIBS cad2skill_detect)
endif()
