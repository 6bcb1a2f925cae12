find_package(embree 3 CONFIG REQUIRED)
find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)
cad2skill_library(cad2skill_render
  SOURCES path_tracer.cc material.cc denoise.cc image_io.cc render_config.cc randomize.cc
  PUBLIC cad2skill_scene cad2skill_core
  PRIVATE embree opencv_core opencv_imgcodecs Threads::Threads)
if(CAD2SKILL_TESTS)
  cad2skill_test(render_test
    SOURCES test/bsdf_test.cc test/path_tracer_test.cc test/material_test.cc
    LIBS cad2skill_render cad2skill_assets opencv_core opencv_imgcodecs)
endif()
