find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc dnn)
cad2skill_library(cad2skill_trajectory
  SOURCES kalman.cc tracks.cc mono_depth.cc foreground.cc gating.cc table_plane.cc
  PUBLIC cad2skill_core cad2skill_detect
  PRIVATE opencv_core opencv_imgproc opencv_dnn)
if(CAD2SKILL_TESTS)
  cad2skill_test(trajectory_test SOURCES test/trajectory_test.cc LIBS cad2skill_trajectory)
  cad2skill_test(perception_test SOURCES test/perception_test.cc LIBS cad2skill_trajectory)
  cad2skill_test(mono_depth_test SOURCES test/mono_depth_test.cc LIBS cad2skill_trajectory)
endif()
