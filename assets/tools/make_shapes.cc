// Writes a set of procedural CAD-like parts and the `objects:` section that names them (one
// class per part), for pretraining and transfer measurements (bench/pretrain.sh):
//
//   make_shapes OUT_DIR [--set pretrain|transfer] [--per-family K] [--seed S]
//               [--format obj|stl] [--instances LO HI] [--large-instances LO HI]
//               [--collision auto|hull|decomposition]
//
// `--instances` is each part's instances per scene, `--large-instances` that of the large parts
// (trays, bins, blocks: 0 1 by default, so that they do not bury the small ones).
// Same arguments, same bytes. Every mesh is checked closed before it is written.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "assets/primitives.h"
#include "assets/shapes.h"
#include "core/error.h"
#include "core/io.h"
#include "core/rng.h"

namespace fs = std::filesystem;
using namespace cad2skill;

int main(int argc, char** argv) {
  CLI::App app{"write procedural CAD-like parts and their objects.yaml"};
  std::string out, set_name = "pretrain", format = "obj", collision = "auto";
  int per_family = 2;
  std::uint64_t seed = 1;
  app.add_option("OUT_DIR", out, "folder for the meshes and objects.yaml")->required();
  app.add_option("--set", set_name, "pretrain or transfer")->capture_default_str();
  app.add_option("--per-family", per_family, "parts per family (one class each)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed")->capture_default_str();
  app.add_option("--format", format, "obj or stl")
      ->check(CLI::IsMember({"obj", "stl"}))
      ->capture_default_str();
  app.add_option("--collision", collision,
                 "physics shape: auto, hull (fast: non-convex parts rest on their hull) or "
                 "decomposition")
      ->check(CLI::IsMember({"auto", "hull", "decomposition"}))
      ->capture_default_str();
  std::vector<int> instances = {1, 2}, large_instances = {0, 1};
  app.add_option("--instances", instances, "instances per scene: LO HI")->expected(2);
  app.add_option("--large-instances", large_instances,
                 "instances per scene of the large parts (trays, bins, blocks): LO HI (0 1)")
      ->expected(2);
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& [flag, range] :
         {std::pair{"--instances", &instances}, std::pair{"--large-instances", &large_instances}}) {
      const int lo = (*range)[0], hi = (*range)[1];
      if (lo < 0 || hi < lo)
        throw UsageError(fmt::format("{} {} {}: need 0 <= LO <= HI", flag, lo, hi));
    }
    const auto set = assets::ParseShapeSet(set_name);
    fs::create_directories(out);
    Rng rng(seed);
    std::string yaml = fmt::format(
        "# Written by make_shapes {} --set {} --per-family {} --seed {} --format {} "
        "--instances {} {} --large-instances {} {} --collision {}\n"
        "# One class per part; millimetres, recentred.\nobjects:\n",
        out, set_name, per_family, seed, format, instances[0], instances[1], large_instances[0],
        large_instances[1], collision);
    for (const auto& family : assets::ShapeFamilies(set)) {
      const auto& range = assets::IsLargeFamily(family) ? large_instances : instances;
      for (int k = 1; k <= per_family; ++k) {
        const std::string name = fmt::format("{}_{}", family, k);
        const Mesh mesh = assets::MakeShape(family, rng);
        const Mesh welded = WeldVertices(mesh, 1e-6);
        if (CountBoundaryEdges(welded) != 0 || !(SignedVolume(mesh) > 0))
          throw Error(fmt::format("{}: the mesh is not closed and outward wound", name));
        const std::string file = name + "." + format;
        if (format == "obj") {
          assets::WriteObj(mesh, fs::path(out) / file);
        } else {
          assets::WriteStl(mesh, fs::path(out) / file);
        }
        const double r = rng.Uniform(0.1, 0.9), g = rng.Uniform(0.1, 0.9),
                     b = rng.Uniform(0.1, 0.9);
        yaml += fmt::format(
            "  - name: {}\n    mesh: {}\n    unit: mm\n    recenter: true\n"
            "    color: [{:.3f}, {:.3f}, {:.3f}]\n    collision: {}\n"
            "    instances: {{integers: [{}, {}]}}\n",
            name, file, r, g, b, collision, range[0], range[1]);
      }
    }
    WriteFileAtomic(fs::path(out) / "objects.yaml", yaml);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
