// The scene the render benchmarks share: configs/paper.yaml's objects dropped as scene 0 and
// randomized as `generate` does it (materials from stream kMaterials, scene 0).
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "dataset/drop_scenes.h"
#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "render/material.h"
#include "render/randomize.h"

namespace cad2skill::bench {

struct BenchScene {
  dataset::ProjectConfig config;
  std::vector<scene::LoadedObject> objects;
  std::vector<const Mesh*> meshes;  // into `objects`
  std::size_t triangles = 0;
  render::RandomizedScene randomized;
  std::unique_ptr<render::ObjectLook> look;  // with `textured`
};

// A textured look for the benchmark's objects: a 512 x 512 base colour (a checker with value
// noise), a normal map of bumps and a glTF metallic-roughness map, mip-mapped as a file's.
inline std::unique_ptr<render::ObjectLook> BenchLook() {
  constexpr int kSize = 512;
  Image<float> color(kSize, kSize, 3), normal(kSize, kSize, 3), mr(kSize, kSize, 3);
  Rng rng(7);
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      const bool light = ((x / 32) + (y / 32)) % 2 == 0;
      const float n = static_cast<float>(rng.Uniform(0.9, 1.1));
      for (int c = 0; c < 3; ++c)
        color.at(x, y, c) = (light ? 0.7f : 0.15f + 0.1f * static_cast<float>(c)) * n;
      const float a = 0.3f * std::sin(static_cast<float>(x) * 0.2f);
      const float b = 0.3f * std::cos(static_cast<float>(y) * 0.15f);
      const Eigen::Vector3f nt = Eigen::Vector3f(a, b, 1).normalized();
      for (int c = 0; c < 3; ++c) normal.at(x, y, c) = 0.5f * (nt[c] + 1);
      mr.at(x, y, 0) = 1;
      mr.at(x, y, 1) = light ? 0.3f : 0.8f;  // roughness
      mr.at(x, y, 2) = light ? 0.f : 1.f;    // metallic
    }
  }
  auto look = std::make_unique<render::ObjectLook>();
  look->textures.push_back(
      std::make_unique<render::Texture>("color", color, render::TexelEncoding::kSrgb));
  look->textures.push_back(std::make_unique<render::Texture>("normal", normal));
  look->textures.push_back(std::make_unique<render::Texture>("mr", mr));
  render::PartMaterial part;
  part.base_color_map = look->textures[0].get();
  part.normal_map = look->textures[1].get();
  part.metallic_roughness_map = look->textures[2].get();
  part.metallic = 0.5f;
  look->parts.push_back(part);
  return look;
}

// The scene; with `textured`, every object gets planar UVs (x, y over 5 cm per repeat) and
// BenchLook, drawn through the files' material path (same instances, poses and lights).
inline BenchScene LoadBenchScene(bool textured = false) {
  BenchScene b;
  b.config = dataset::LoadProjectConfig(std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml");
  b.objects = scene::LoadObjects(b.config.scene);
  const physics_drop::Dropper dropper(b.objects, b.config.scene.room, b.config.drop);
  const scene::SceneRecord record = dataset::DropScene(b.config, dropper, 0);
  if (textured) {
    b.look = BenchLook();
    for (auto& o : b.objects) {
      o.mesh.uvs.clear();
      for (const auto& p : o.mesh.positions) o.mesh.uvs.emplace_back(p.x() / 0.05f, p.y() / 0.05f);
      o.mesh.triangle_materials.assign(o.mesh.triangles.size(), 0);
    }
  }
  for (const auto& o : b.objects) {
    b.meshes.push_back(&o.mesh);
    b.triangles += o.mesh.NumTriangles();
  }
  Rng rng(DeriveSeed(b.config.seed, RngStream::kMaterials, {0}));
  b.randomized = render::RandomizeScene(record, b.config.render, nullptr, rng);
  if (textured) {
    // The same draws as the flat scene (its lights and room), the objects' materials swapped.
    for (auto& inst : b.randomized.scene.instances) inst.material.look = b.look.get();
  }
  return b;
}

}  // namespace cad2skill::bench
