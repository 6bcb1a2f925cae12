// Denoiser benchmark (issue 18: <= 0.1 s at 640 x 480 with the same PSNR): one 16-spp render of
// the benchmark scene at --size, the denoiser timed over --repeat runs (median) with its split
// by pass, and PSNR of the raw and denoised images against --ref-spp samples at --psnr-size.
// --save FILE writes the denoised image (raw floats) and --compare FILE reports how far this
// build's result is from a saved one (max difference and PSNR between them): the check that a
// faster denoiser gives the same image.
//
//   bench_denoise [--threads N] [--size WxH] [--repeat N] [--psnr-size WxH] [--ref-spp N]
//                 [--no-psnr] [--save FILE] [--compare FILE]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "core/memory.h"
#include "core/rng.h"
#include "render/denoise.h"
#include "render/path_tracer.h"
#include "render/randomize.h"

#include "bench/bench_scene.h"

using namespace cad2skill;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  // As the cad2skill binary runs (cli/main.cc): freed buffers stay in the process, so each
  // image's buffers are not mapped and faulted in anew.
  KeepFreedMemory();
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int width = 640, height = 480, psnr_w = 320, psnr_h = 240, repeat = 5, ref_spp = 1024;
  bool psnr = true;
  std::string save, compare;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--threads") && more)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--size") && more)
      std::sscanf(argv[++i], "%dx%d", &width, &height);
    else if (!std::strcmp(argv[i], "--psnr-size") && more)
      std::sscanf(argv[++i], "%dx%d", &psnr_w, &psnr_h);
    else if (!std::strcmp(argv[i], "--repeat") && more)
      repeat = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--ref-spp") && more)
      ref_spp = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-psnr"))
      psnr = false;
    else if (!std::strcmp(argv[i], "--save") && more)
      save = argv[++i];
    else if (!std::strcmp(argv[i], "--compare") && more)
      compare = argv[++i];
    else {
      std::fprintf(stderr, "bench_denoise: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  try {
    const bench::BenchScene bs = bench::LoadBenchScene();
    const auto& config = bs.config;
    render::PathTracer tracer(bs.meshes);
    tracer.SetScene(bs.randomized.scene);
    Rng cam_rng(DeriveSeed(config.seed, RngStream::kCameras, {0, 0}));
    const CameraIntrinsics cam = config.render.camera.intrinsics.Resized(width, height);
    const auto view = render::SampleView(tracer, bs.randomized, config.render.camera, cam, cam_rng);
    render::RenderSettings settings;
    settings.spp = 16;
    settings.threads = threads;
    settings.seed = 1;
    const auto result = tracer.Render(cam, view.world_from_camera, settings);
    const auto& dc = config.render.render.denoiser;

    std::vector<double> totals;
    std::vector<render::DenoiseProfile> profiles;
    Image<float> denoised;
    render::Denoise(result, dc);  // warm-up
    for (int i = 0; i < repeat; ++i) {
      render::DenoiseProfile p;
      const auto t0 = Clock::now();
      denoised = render::Denoise(result, dc, &p);
      totals.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      profiles.push_back(p);
    }
    const std::size_t mid =
        static_cast<std::size_t>(std::min_element(totals.begin(), totals.end()) - totals.begin());
    std::vector<double> sorted = totals;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    const auto& p = profiles[mid];
    std::printf(
        "denoise %dx%d, %d levels, %d thread(s): median %.3f s over %d runs, fastest "
        "%.3f s (goal <= 0.1 s: ratio %.2f)\n",
        width, height, dc.levels, threads, median, repeat, totals[mid], 0.1 / median);
    std::printf(
        "  fastest run's split: demodulate %.3f, fireflies %.3f, variance %.3f, "
        "a-trous %.3f, remodulate %.3f s\n",
        p.demodulate_s, p.firefly_s, p.variance_s, p.atrous_s, p.remodulate_s);

    if (!save.empty()) {
      std::ofstream(save, std::ios::binary)
          .write(reinterpret_cast<const char*>(denoised.data()),
                 static_cast<std::streamsize>(denoised.size() * sizeof(float)));
      std::printf("  saved %s\n", save.c_str());
    }
    if (!compare.empty()) {
      std::ifstream in(compare, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), {});
      if (bytes.size() != denoised.size() * sizeof(float)) {
        std::fprintf(stderr, "bench_denoise: %s is not a saved %dx%d image\n", compare.c_str(),
                     width, height);
        return 1;
      }
      Image<float> other(width, height, 3);
      std::memcpy(other.data(), bytes.data(), bytes.size());
      float max_diff = 0;
      for (std::size_t i = 0; i < other.size(); ++i)
        max_diff = std::max(max_diff, std::abs(other.data()[i] - denoised.data()[i]));
      std::printf("  against %s: max difference %.3g (linear), PSNR %.2f dB\n", compare.c_str(),
                  max_diff, render::Psnr(denoised, other));
    }

    if (psnr) {
      const CameraIntrinsics small = cam.Resized(psnr_w, psnr_h);
      settings.seed = 7;
      settings.spp = ref_spp;
      const auto reference = tracer.Render(small, view.world_from_camera, settings);
      settings.spp = 16;
      settings.seed = 116;
      const auto r = tracer.Render(small, view.world_from_camera, settings);
      std::printf("  PSNR at %dx%d against %d spp: raw 16 spp %.2f dB, denoised %.2f dB\n", psnr_w,
                  psnr_h, ref_spp, render::Psnr(r.color, reference.color),
                  render::Psnr(render::Denoise(r, dc), reference.color));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_denoise: %s\n", e.what());
    return 1;
  }
  return 0;
}
