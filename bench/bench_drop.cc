// Milliseconds per dropped scene of 25 instances of the paper's six objects, on one core.
// Reference measured on this kind of machine (shared/TOOLCHAIN.md): about 0.2 s per 20-object
// scene with hulls of about 40 vertices. Goal (issue 18): a median of at most 0.25 s.
//
// Plausibility of the settled poses: each scene's result is simulated for another `--after`
// seconds from rest with the rest test off, at 480 Hz and 20 solver iterations; the largest move of
// any instance in that time, the instances that move more than 5 mm, the pieces inside an open box
// (--boxes, the paper's two by default: the origin within the box's bounds) that are not inside it
// any more, and the deepest penetration.
//
//   bench_drop [--scenes N] [--config FILE] [--hz RATE] [--after S] [--boxes A,B]
//              [--set KEY=VALUE]...
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/rng.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"

int main(int argc, char** argv) {
  using namespace cad2skill;
  int scenes = 10;
  std::string config_file = std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml";
  double after_s = 2;
  std::string boxes = "grayBox,blueBox";
  std::vector<std::string> overrides;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scenes")) scenes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--config")) config_file = argv[i + 1];
    if (!std::strcmp(argv[i], "--after")) after_s = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--set")) overrides.push_back(argv[i + 1]);
    if (!std::strcmp(argv[i], "--boxes")) boxes = argv[i + 1];
    if (!std::strcmp(argv[i], "--hz"))
      overrides.push_back(std::string("drop.step_hz=") + argv[i + 1]);
  }
  try {
    const auto config = dataset::LoadProjectConfig(config_file, overrides);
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
    // The reference: from the settled poses, `after_s` more seconds with no early stop.
    physics_drop::DropConfig after_cfg = config.drop;
    after_cfg.sleep_at_rest = false;
    after_cfg.min_time_s = after_cfg.max_time_s = after_s;
    after_cfg.step_hz = 480;  // the reference is stepped finely, whatever the drop's rate
    after_cfg.solver_iterations = 20;
    const physics_drop::Dropper after(objects, config.scene.room, after_cfg);
    // Open boxes and their bounds in their own frame.
    std::vector<int> open_boxes;
    std::vector<AxisBox> box_bounds(objects.size());
    for (std::size_t k = 0; k < objects.size(); ++k) {
      for (const auto& p : objects[k].mesh.positions) box_bounds[k].Extend(p.cast<double>());
      if (("," + boxes + ",").find("," + objects[k].spec.name + ",") != std::string::npos)
        open_boxes.push_back(static_cast<int>(k));
    }
    // Bit b of the result: the piece's origin lies inside the b-th open box instance's bounds.
    auto inside = [&](const std::vector<scene::PlacedInstance>& all, std::size_t i) {
      unsigned bits = 0, b = 0;
      for (const auto& box : all) {
        if (std::find(open_boxes.begin(), open_boxes.end(), box.object) == open_boxes.end())
          continue;
        const Eigen::Vector3d p =
            box.world_from_object.inverse() * all[i].world_from_object.translation();
        const AxisBox& bb = box_bounds[static_cast<std::size_t>(box.object)];
        if ((p.array() >= bb.min.array()).all() && (p.array() <= bb.max.array()).all())
          bits |= 1u << b;
        ++b;
      }
      return bits;
    };
    // 25 instances: the two boxes and 23 pieces.
    std::vector<int> instances = {0, 1};
    for (int i = 0; i < 23; ++i) instances.push_back(2 + i % 4);
    std::vector<double> ms, sim_s, later_move;
    int at_rest = 0, in_boxes = 0, box_changes = 0, moving_later = 0, placed = 0;
    double deepest = 0, deepest_after = 0;
    for (int s = 0; s < scenes; ++s) {
      Rng rng(DeriveSeed(config.seed, RngStream::kDrop, {static_cast<std::uint64_t>(s)}));
      const auto t0 = std::chrono::steady_clock::now();
      const auto r = dropper.Drop(instances, rng);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      sim_s.push_back(r.diagnostics.simulated_time_s);
      at_rest += r.diagnostics.all_at_rest;
      deepest = std::max(deepest, r.diagnostics.max_penetration_m);
      if (after_s <= 0) continue;
      const auto later = after.Settle(r.instances);
      double moved = 0;
      for (std::size_t i = 0; i < r.instances.size(); ++i) {
        const double d = (later.instances[i].world_from_object.translation() -
                          r.instances[i].world_from_object.translation())
                             .norm();
        moved = std::max(moved, d);
        moving_later += d > 0.005;
        ++placed;
        const unsigned before_bits = inside(r.instances, i);
        in_boxes += before_bits != 0;
        box_changes += (before_bits & ~inside(later.instances, i)) != 0;
      }
      later_move.push_back(moved);
      deepest_after = std::max(deepest_after, later.diagnostics.max_penetration_m);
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
    if (!later_move.empty()) {
      std::sort(later_move.begin(), later_move.end());
      std::printf(
          "  %.1f s more from the settled poses: largest move per scene median %.2f mm, max "
          "%.2f mm; instances moving more than 5 mm %d/%d; pieces in open boxes (%s) %d, "
          "of them leaving %d; deepest penetration then %.2f mm (margin %.1f "
          "mm)\n",
          after_s, 1000 * later_move[later_move.size() / 2], 1000 * later_move.back(), moving_later,
          placed, boxes.c_str(), in_boxes, box_changes, 1000 * deepest_after,
          1000 * config.drop.margin_m);
    }
    std::printf("  ratio to the reference (200 ms per 20-object scene): %.2fx\n", mean / 200.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_drop: %s\n", e.what());
    return 1;
  }
  return 0;
}
