cad2skill_library(cad2skill_dmp
  SOURCES dmp.cc
  PUBLIC cad2skill_core
  PRIVATE nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(dmp_test SOURCES test/dmp_test.cc LIBS cad2skill_dmp)
endif()
