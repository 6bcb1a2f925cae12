// Milliseconds per dropped scene of 25 instances of the paper's six objects, on one core.
// Reference measured on this kind of machine (shared/TOOLCHAIN.md): about 0.2 s per 20-object
// scene with hulls of about 40 vertices.
//
//   bench_drop [--scenes N] [--config FILE] [--hz RATE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

#include "core/rng.h"
#include "physics_drop/drop.h"
#include "pipeline/project_config.h"

int main(int argc, char** argv) {
  using namespace cad2skill;
  int scenes = 10;
  std::string config_file = std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml";
  std::vector<std::string> overrides;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scenes")) scenes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--config")) config_file = argv[i + 1];
    if (!std::strcmp(argv[i], "--hz"))
      overrides.push_back(std::string("drop.step_hz=") + argv[i + 1]);
  }
  try {
    const auto config = pipeline::LoadProjectConfig(config_file, overrides);
    const auto objects = scene::LoadObjects(config.scene);
    const auto t_build = std::chrono::steady_clock::now();
    const physics_drop::Dropper dropper(objects, config.scene.room, config.drop);
    const double build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_build)
            .count();
    std::printf("collision shapes (built once, %.1f ms):\n", build_ms);
    for (std::size_t k = 0; k < objects.size(); ++k) {
      const auto& info = dropper.collision_info(static_cast<int>(k));
      std::printf("  %-14s %-13s %2d part(s) %4d vertices  volume/hull %.3f\n",
                  objects[k].spec.name.c_str(), info.decomposed ? "decomposition" : "hull",
                  info.parts, info.vertices, info.volume_ratio);
    }
    // 25 instances: the two boxes and 23 pieces.
    std::vector<int> instances = {0, 1};
    for (int i = 0; i < 23; ++i) instances.push_back(2 + i % 4);
    std::vector<double> ms, sim_s;
    int at_rest = 0;
    double deepest = 0;
    for (int s = 0; s < scenes; ++s) {
      Rng rng(DeriveSeed(config.seed, RngStream::kDrop, {static_cast<std::uint64_t>(s)}));
      const auto t0 = std::chrono::steady_clock::now();
      const auto r = dropper.Drop(instances, rng);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      sim_s.push_back(r.diagnostics.simulated_time_s);
      at_rest += r.diagnostics.all_at_rest;
      deepest = std::max(deepest, r.diagnostics.max_penetration_m);
    }
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    const double mean = std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size();
    const double mean_sim = std::accumulate(sim_s.begin(), sim_s.end(), 0.0) / sim_s.size();
    std::printf("\n%d scenes x 25 instances, one thread, %.0f Hz\n", scenes, config.drop.step_hz);
    std::printf("  ms per scene: mean %.0f  median %.0f  min %.0f  max %.0f\n", mean,
                sorted[sorted.size() / 2], sorted.front(), sorted.back());
    std::printf(
        "  simulated s per scene: mean %.2f; scenes at rest: %d/%d; deepest penetration "
        "%.2f mm\n",
        mean_sim, at_rest, scenes, 1000 * deepest);
    std::printf("  ms per simulated second: %.0f\n", mean / mean_sim);
    std::printf("  ratio to the reference (200 ms per 20-object scene): %.2fx\n", mean / 200.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_drop: %s\n", e.what());
    return 1;
  }
  return 0;
}
