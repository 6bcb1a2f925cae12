cad2skill_library(cad2skill_segmentation
  SOURCES gmm.cc segment.cc
  PUBLIC cad2skill_core
  PRIVATE nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(segmentation_test SOURCES test/segment_test.cc LIBS cad2skill_segmentation)
endif()
