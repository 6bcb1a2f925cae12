// The scene the render benchmarks share: configs/paper.yaml's objects dropped as scene 0 and
// randomized as `generate` does it (materials from stream kMaterials, scene 0).
#pragma once

#include <string>
#include <vector>

#include "core/rng.h"
#include "dataset/drop_scenes.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "render/randomize.h"

namespace cad2skill::bench {

struct BenchScene {
  dataset::ProjectConfig config;
  std::vector<scene::LoadedObject> objects;
  std::vector<const Mesh*> meshes;  // into `objects`
  std::size_t triangles = 0;
  render::RandomizedScene randomized;
};

inline BenchScene LoadBenchScene() {
  BenchScene b;
  b.config = dataset::LoadProjectConfig(std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml");
  b.objects = scene::LoadObjects(b.config.scene);
  const physics_drop::Dropper dropper(b.objects, b.config.scene.room, b.config.drop);
  const scene::SceneRecord record = dataset::DropScene(b.config, dropper, 0);
  for (const auto& o : b.objects) {
    b.meshes.push_back(&o.mesh);
    b.triangles += o.mesh.NumTriangles();
  }
  Rng rng(DeriveSeed(b.config.seed, RngStream::kMaterials, {0}));
  b.randomized = render::RandomizeScene(record, b.config.render, nullptr, rng);
  return b;
}

}  // namespace cad2skill::bench
