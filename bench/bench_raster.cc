// Frames per second of the EGL rasterizer on a dropped scene of the six built-in objects in the
// randomized room, at 640x480 and 1280x720 (colour, ids and depth read back), beside the path
// tracer's ids-and-depth pass on the same view.
//
//   bench_raster [--frames 30] [--textured]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/memory.h"
#include "core/rng.h"
#include "dataset/drop_scenes.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "render/path_tracer.h"
#include "render/randomize.h"
#include "render/rasterizer.h"

#include "bench/bench_scene.h"

int main(int argc, char** argv) {
  using namespace cad2skill;
  // As the cad2skill binary runs (cli/main.cc): freed buffers stay in the process, so each
  // image's buffers are not mapped and faulted in anew.
  KeepFreedMemory();
  using Clock = std::chrono::steady_clock;
  int frames = 30;
  bool textured = false;  // the objects with a textured look (bench_scene.h)
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--textured")) textured = true;
  }
  try {
    const bench::BenchScene bs = bench::LoadBenchScene(textured);
    const auto& config = bs.config;
    const auto& randomized = bs.randomized;
    const auto& meshes = bs.meshes;
    render::PathTracer tracer(meshes);
    tracer.SetScene(randomized.scene);
    Rng cam_rng(DeriveSeed(config.seed, RngStream::kCameras, {0, 0}));
    const CameraIntrinsics base = config.render.camera.intrinsics;
    const auto view = render::SampleView(tracer, randomized, config.render.camera, base, cam_rng);
    for (const bool shadows : {true, false}) {
      render::RasterSettings settings;
      settings.shadows = shadows;
      const auto t_init = Clock::now();
      render::Rasterizer raster(meshes, settings);
      raster.SetScene(randomized.scene);
      const double init_s = std::chrono::duration<double>(Clock::now() - t_init).count();
      std::printf(
          "scene: %zu instances, %zu mesh triangles, objects %s; renderer %s; shadows %s; context, "
          "upload and room bake %.0f ms\n",
          randomized.scene.instances.size(), bs.triangles, textured ? "textured" : "flat",
          raster.renderer_name().c_str(), shadows ? "on" : "off", 1000 * init_s);
      for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}}) {
        const CameraIntrinsics cam = base.Resized(w, h);
        const auto t_first = Clock::now();
        raster.Render(cam, view.world_from_camera);
        const double first_s = std::chrono::duration<double>(Clock::now() - t_first).count();
        const auto t0 = Clock::now();
        for (int f = 0; f < frames; ++f) raster.Render(cam, view.world_from_camera);
        const double s = std::chrono::duration<double>(Clock::now() - t0).count() / frames;
        const auto t1 = Clock::now();
        tracer.RenderIds(cam, view.world_from_camera);
        const double ids_s = std::chrono::duration<double>(Clock::now() - t1).count();
        std::printf(
            "%4dx%-4d raster %.1f ms/frame (%.1f fps; first frame %.0f ms); path tracer ids+depth "
            "%.1f ms\n",
            w, h, 1000 * s, 1 / s, 1000 * first_s, 1000 * ids_s);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_raster: %s\n", e.what());
    return 1;
  }
  return 0;
}
