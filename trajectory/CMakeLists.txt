cad2skill_library(cad2skill_trajectory
  SOURCES kalman.cc tracks.cc
  PUBLIC cad2skill_core cad2skill_detect)
if(CAD2SKILL_TESTS)
  cad2skill_test(trajectory_test SOURCES test/trajectory_test.cc LIBS cad2skill_trajectory)
endif()
