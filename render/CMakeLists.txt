find_package(embree 3 CONFIG REQUIRED)
find_package(OpenCV 4 CONFIG REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
cad2skill_library(cad2skill_render
  SOURCES path_tracer.cc material.cc texture.cc object_look.cc denoise.cc image_io.cc render_config.cc randomize.cc
    rasterizer.cc renderer.cc
  PUBLIC cad2skill_scene cad2skill_core
  PRIVATE embree opencv_core opencv_imgcodecs Threads::Threads OpenGL::OpenGL OpenGL::EGL)
# The denoiser's taps are branch-free selects that GCC vectorizes only when it may assume that
# floating-point operations do not trap; the values computed are the same (IEEE results, no
# fast-math reassociation). No contraction into fused multiply-adds: the AVX-512 clone's ISA has
# them, and with them it would round otherwise than the AVX2 and baseline clones.
set_source_files_properties(denoise.cc PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-ffp-contract=off")
# The path tracer's loops over a packet's lanes (render/path_lanes.h) likewise, and with sqrt
# free of errno; no contraction into fused multiply-adds, so that every lane, vector or scalar,
# AVX2 or baseline, rounds as the scalar code. -Wno-psabi: the lanes' 32-byte vectors never
# cross a call (always inlined), so GCC's note on their calling convention does not apply.
set_source_files_properties(path_tracer.cc PROPERTIES COMPILE_OPTIONS
  "-fno-trapping-math;-fno-math-errno;-ffp-contract=off;-Wno-psabi")
if(CAD2SKILL_TESTS)
  cad2skill_test(render_test
    SOURCES test/bsdf_test.cc test/path_lanes_test.cc test/path_tracer_test.cc test/material_test.cc test/rasterizer_test.cc test/renderer_test.cc
      test/denoise_test.cc test/randomize_test.cc test/image_io_test.cc test/look_test.cc
    LIBS cad2skill_render cad2skill_assets opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)
endif()
