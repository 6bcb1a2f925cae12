// End-to-end images per hour of `generate` on this machine at the config's defaults (640x480,
// 16 samples, denoised), with the time split by stage. Goal (issue 18): 3,000 images per hour
// on 2 cores, the paper's 18,750 in under 6.5 hours. The speed-up from one core to two:
// `taskset -c 0 bench_generate` against `bench_generate` (goal 1.8).
//
//   bench_generate [--scenes N] [--views N]
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/memory.h"
#include "dataset/generate.h"

int main(int argc, char** argv) {
  using namespace cad2skill;
  // As the cad2skill binary runs (cli/main.cc): freed buffers stay in the process, so each
  // image's buffers are not mapped and faulted in anew.
  KeepFreedMemory();
  int scenes = 2, views = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scenes")) scenes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--views")) views = std::atoi(argv[i + 1]);
  }
  try {
    const auto config =
        dataset::LoadProjectConfig(std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml");
    dataset::GenerateOptions options;
    options.scenes = scenes;
    options.render.views = views;
    options.out = std::filesystem::temp_directory_path() / "cad2skill_bench_generate";
    std::filesystem::remove_all(options.out);
    const auto s = dataset::RunGenerate(config, options);
    std::filesystem::remove_all(options.out);
    const auto& r = s.render;
    const double per_image = s.total_s / s.images;
    std::printf("%d scenes x %d views at %dx%d, %d spp, denoised: %d images in %.1f s\n", scenes,
                views, config.render.camera.intrinsics.width,
                config.render.camera.intrinsics.height, config.render.render.spp, s.images,
                s.total_s);
    std::printf(
        "  seconds per image by stage: physics %.3f, scene setup and cameras %.3f, "
        "render %.3f, denoise %.3f, masks %.3f, annotate %.3f, encode %.3f\n",
        s.physics_s / s.images, (r.setup + r.cameras) / s.images, r.render / s.images,
        r.denoise / s.images, r.masks / s.images, s.annotate_s / s.images, r.encode / s.images);
    std::printf(
        "  %.2f s per image: %.0f images per hour (goal 3000); the paper's "
        "18,750 images in %.1f hours\n",
        per_image, 3600 / per_image, 18750 * per_image / 3600);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_generate: %s\n", e.what());
    return 1;
  }
  return 0;
}
