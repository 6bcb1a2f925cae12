find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc)
cad2skill_library(cad2skill_task
  SOURCES task_model.cc imitate.cc plots.cc
  PUBLIC cad2skill_core cad2skill_dmp cad2skill_segmentation cad2skill_trajectory
  PRIVATE cad2skill_recording cad2skill_detect opencv_core opencv_imgproc nlohmann_json::nlohmann_json)
if(CAD2SKILL_TESTS)
  cad2skill_test(task_test SOURCES test/task_test.cc
    LIBS cad2skill_task cad2skill_demo cad2skill_recording)
endif()
