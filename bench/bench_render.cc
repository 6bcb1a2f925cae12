// Renderer benchmark, all in one run on this machine:
//  1. Embree's raw ray throughput on a dropped scene of the six built-in objects (primary,
//     diffuse-bounce and shadow rays; single rays and 16-wide packets);
//  2. the path tracer's own rays per second, as a fraction of the single-ray ceiling for the
//     same mix of rays;
//  3. seconds per 640x480 image at 16 samples plus denoising;
//  4. PSNR of 16, 64 and 256 samples, with and without the denoiser, against 1024 samples
//     (at --psnr-size, 320x240 by default, to keep the reference affordable).
//
//   bench_render [--threads N] [--psnr-size WxH] [--no-psnr] [--light-selection] [--textured]
//                [--packet N]   (paths traced together, 1-16: RenderSettings::packet)
//                [--psnr-seeds N]   (each row's PSNR over N seeds: mean, min and max; 1)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "core/memory.h"
#include "core/rng.h"
#include "dataset/drop_scenes.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "render/denoise.h"
#include "render/path_tracer.h"
#include "render/randomize.h"

#include "bench/bench_scene.h"

using namespace cad2skill;
using Clock = std::chrono::steady_clock;

static double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

int main(int argc, char** argv) {
  // As the cad2skill binary runs (cli/main.cc): freed buffers stay in the process, so each
  // image's buffers are not mapped and faulted in anew.
  KeepFreedMemory();
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int psnr_w = 320, psnr_h = 240;
  bool psnr = true;
  bool light_selection = false;
  bool textured = false;  // the objects with a textured look (bench_scene.h)
  int packet = render::RenderSettings().packet;
  int psnr_seeds = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "--psnr-size") && i + 1 < argc) {
      std::sscanf(argv[++i], "%dx%d", &psnr_w, &psnr_h);
    }
    if (!std::strcmp(argv[i], "--no-psnr")) psnr = false;
    if (!std::strcmp(argv[i], "--light-selection")) light_selection = true;
    if (!std::strcmp(argv[i], "--textured")) textured = true;
    if (!std::strcmp(argv[i], "--packet") && i + 1 < argc) packet = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "--psnr-seeds") && i + 1 < argc) {
      psnr_seeds = std::max(1, std::atoi(argv[++i]));
    }
  }
  try {
    const bench::BenchScene bs = bench::LoadBenchScene(textured);
    const auto& config = bs.config;
    const auto& randomized = bs.randomized;
    const auto t_build = Clock::now();
    render::PathTracer tracer(bs.meshes);
    const double build_s = Seconds(t_build);
    const auto t_top = Clock::now();
    tracer.SetScene(randomized.scene);
    const double top_s = Seconds(t_top);
    Rng cam_rng(DeriveSeed(config.seed, RngStream::kCameras, {0, 0}));
    const CameraIntrinsics cam = config.render.camera.intrinsics;
    const auto view = render::SampleView(tracer, randomized, config.render.camera, cam, cam_rng);
    std::printf("scene: %zu instances, %zu mesh triangles, room material %s, objects %s\n",
                randomized.scene.instances.size(), bs.triangles, randomized.room_material.c_str(),
                textured ? "textured" : "flat");
    std::printf("BVH builds: meshes %.2f ms (once), top level %.3f ms (per scene)\n\n",
                1000 * build_s, 1000 * top_s);

    const auto tp = render::MeasureRayThroughput(tracer, cam, view.world_from_camera, threads);
    std::printf("Embree ceiling, %d thread(s), Mrays/s   single   16-packet\n", threads);
    std::printf("  primary                          %7.2f   %7.2f\n", tp.primary_single / 1e6,
                tp.primary_packet / 1e6);
    std::printf("  diffuse bounce                   %7.2f   %7.2f\n", tp.bounce_single / 1e6,
                tp.bounce_packet / 1e6);
    std::printf("  shadow                           %7.2f   %7.2f\n\n", tp.shadow_single / 1e6,
                tp.shadow_packet / 1e6);

    render::RenderSettings settings;
    settings.spp = 16;
    settings.threads = threads;
    settings.light_selection = light_selection;
    settings.packet = packet;
    settings.seed = 1;
    tracer.Render(cam, view.world_from_camera, settings);  // warm-up
    const auto t0 = Clock::now();
    const auto result = tracer.Render(cam, view.world_from_camera, settings);
    const double render_s = Seconds(t0);
    const auto t1 = Clock::now();
    const auto denoised = render::Denoise(result, config.render.render.denoiser);
    const double denoise_s = Seconds(t1);
    const double ceiling_s = result.camera_rays / tp.primary_single +
                             result.bounce_rays / tp.bounce_single +
                             result.shadow_rays / tp.shadow_single;
    const double packet_ceiling_s = result.camera_rays / tp.primary_packet +
                                    result.bounce_rays / tp.bounce_packet +
                                    result.shadow_rays / tp.shadow_packet;
    std::printf("path tracer, %dx%d, 16 spp, %d bounces, %d thread(s), packets of %d paths\n",
                cam.width, cam.height, settings.max_bounces, threads, settings.packet);
    std::printf("  rays: %.2f M camera, %.2f M bounce, %.2f M shadow\n", result.camera_rays / 1e6,
                result.bounce_rays / 1e6, result.shadow_rays / 1e6);
    std::printf(
        "  render %.2f s (%.2f Mrays/s), denoise %.2f s, total %.2f s per image "
        "(goal <= 1.2 s)\n",
        render_s, result.rays / render_s / 1e6, denoise_s, render_s + denoise_s);
    std::printf(
        "  the same rays at Embree's single-ray ceiling: %.2f s; ratio %.2f (goal >= "
        "0.8)\n",
        ceiling_s, ceiling_s / render_s);
    std::printf(
        "  the same rays at Embree's 16-packet ceiling: %.2f s; ratio %.2f (or goal >= "
        "0.5)\n\n",
        packet_ceiling_s, packet_ceiling_s / render_s);

    if (psnr) {
      const CameraIntrinsics small = cam.Resized(psnr_w, psnr_h);
      settings.seed = 7;
      settings.spp = 1024;
      const auto tr = Clock::now();
      const auto reference = tracer.Render(small, view.world_from_camera, settings);
      std::printf(
          "PSNR (dB, after the display transform) against 1024 spp at %dx%d (reference "
          "%.1f s)\n",
          psnr_w, psnr_h, Seconds(tr));
      // Another seed is another noise: over several, the mean and the spread show what a
      // change of the sampler's random numbers alone moves.
      if (psnr_seeds == 1) {
        std::printf("  spp   raw     denoised\n");
      } else {
        std::printf("  spp   raw (mean, min-max)     denoised (mean, min-max) over %d seeds\n",
                    psnr_seeds);
      }
      for (int spp : {16, 64, 256}) {
        settings.spp = spp;
        double sum[2] = {0, 0}, lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
        for (int i = 0; i < psnr_seeds; ++i) {
          settings.seed =
              100 + static_cast<std::uint64_t>(spp) + 1000 * static_cast<std::uint64_t>(i);
          const auto r = tracer.Render(small, view.world_from_camera, settings);
          const auto d = render::Denoise(r, config.render.render.denoiser);
          const double v[2] = {render::Psnr(r.color, reference.color),
                               render::Psnr(d, reference.color)};
          for (int j = 0; j < 2; ++j) {
            sum[j] += v[j];
            lo[j] = std::min(lo[j], v[j]);
            hi[j] = std::max(hi[j], v[j]);
          }
        }
        if (psnr_seeds == 1) {
          std::printf("  %4d  %6.2f  %6.2f\n", spp, sum[0], sum[1]);
        } else {
          std::printf("  %4d  %6.2f  %6.2f-%6.2f     %6.2f  %6.2f-%6.2f\n", spp,
                      sum[0] / psnr_seeds, lo[0], hi[0], sum[1] / psnr_seeds, lo[1], hi[1]);
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_render: %s\n", e.what());
    return 1;
  }
  return 0;
}
