find_package(embree 3 CONFIG REQUIRED)
find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
cad2skill_library(cad2skill_render
  SOURCES path_tracer.cc material.cc denoise.cc image_io.cc render_config.cc randomize.cc
    rasterizer.cc
  PUBLIC cad2skill_scene cad2skill_core
  PRIVATE embree opencv_core opencv_imgcodecs Threads::Threads OpenGL::OpenGL OpenGL::EGL)
if(CAD2SKILL_TESTS)
  cad2skill_test(render_test
    SOURCES test/bsdf_test.cc test/path_tracer_test.cc test/material_test.cc test/rasterizer_test.cc
    LIBS cad2skill_render cad2skill_assets opencv_core opencv_imgcodecs)
endif()
