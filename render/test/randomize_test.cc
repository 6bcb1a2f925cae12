// The per-instance base colours RandomizeScene draws: a plain colour as it is, a range between
// two colours, any hue.
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "core/color.h"
#include "core/rng.h"
#include "render/object_look.h"
#include "render/randomize.h"

namespace cad2skill::render {
namespace {

TEST(Color, HsvRoundTripAndKnownValues) {
  EXPECT_TRUE(HsvToRgb(0, 1, 1).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(HsvToRgb(2, 1, 0.5).isApprox(Eigen::Vector3d(0, 0.5, 0)));
  EXPECT_TRUE(HsvToRgb(4.5, 0.5, 1).isApprox(Eigen::Vector3d(0.75, 0.5, 1)));
  EXPECT_TRUE(HsvToRgb(6.5, 1, 1).isApprox(HsvToRgb(0.5, 1, 1)));  // wraps
  Rng rng(5);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d rgb(rng.Uniform(), rng.Uniform(), rng.Uniform());
    const Eigen::Vector3d hsv = RgbToHsv(rgb);
    EXPECT_GE(hsv.x(), 0);
    EXPECT_LT(hsv.x(), 6);
    EXPECT_LT((HsvToRgb(hsv.x(), hsv.y(), hsv.z()) - rgb).norm(), 1e-12) << rgb.transpose();
  }
  EXPECT_EQ(RgbToHsv(Eigen::Vector3d(0.3, 0.3, 0.3)), Eigen::Vector3d(0, 0, 0.3));
}

TEST(RandomizeScene, BaseColoursPlainRangedAndAnyHue) {
  scene::SceneRecord record;
  scene::ObjectSpec plain, ranged, hue;
  plain.color = {0.2, 0.4, 0.6};
  ranged.color = {0.8, 0.56, 0.45};
  ranged.color_to = std::array<double, 3>{0.1, 0.05, 0.03};
  hue.color = {0.6, 0.06, 0.06};  // HSV (0, 0.9, 0.6)
  hue.color_to = std::array<double, 3>{0.03, 0.027, 0.027};
  hue.random_hue = true;
  record.objects = {plain, ranged, hue};
  constexpr int kEach = 300;
  for (int o = 0; o < 3; ++o) {
    for (int i = 0; i < kEach; ++i) {
      scene::PlacedInstance p;
      p.object = o;
      record.instances.push_back(p);
    }
  }
  RenderSetup setup;
  setup.materials.color_jitter = 0;  // the base colour alone
  Rng rng(11);
  const RandomizedScene r = RandomizeScene(record, setup, nullptr, rng);
  ASSERT_EQ(r.scene.instances.size(), 3u * kEach);
  double t_min = 1, t_max = 0;
  std::set<int> sectors;
  for (int i = 0; i < 3 * kEach; ++i) {
    const Eigen::Vector3d c =
        r.scene.instances[static_cast<std::size_t>(i)].material.color_a.cast<double>();
    if (i < kEach) {
      EXPECT_LT((c - Eigen::Vector3d(0.2, 0.4, 0.6)).norm(), 1e-6);
    } else if (i < 2 * kEach) {
      // On the segment from `color` to `color_to`.
      const Eigen::Vector3d a(0.8, 0.56, 0.45), b(0.1, 0.05, 0.03);
      const double t = (c - a).dot(b - a) / (b - a).squaredNorm();
      EXPECT_GE(t, -1e-6);
      EXPECT_LE(t, 1 + 1e-6);
      EXPECT_LT((a + t * (b - a) - c).norm(), 1e-5);
      t_min = std::min(t_min, t);
      t_max = std::max(t_max, t);
    } else {
      // Saturation and value from the range's ends (0.9 / 0.6 to 0.1 / 0.03), any hue.
      const Eigen::Vector3d hsv = RgbToHsv(c);
      EXPECT_GE(hsv.y(), 0.1 - 1e-4);
      EXPECT_LE(hsv.y(), 0.9 + 1e-4);
      EXPECT_GE(hsv.z(), 0.03 - 1e-5);
      EXPECT_LE(hsv.z(), 0.6 + 1e-5);
      sectors.insert(static_cast<int>(hsv.x()));
    }
  }
  EXPECT_LT(t_min, 0.05);  // the whole range is drawn
  EXPECT_GT(t_max, 0.95);
  EXPECT_EQ(sectors.size(), 6u);  // every hue sector
}

}  // namespace
}  // namespace cad2skill::render

namespace cad2skill::render {
namespace {

// An object with a look keeps it per instance, jittered within the configured ranges (or, with
// file_replace_probability, a flat random material); objects without one are drawn as before.
TEST(RandomizeScene, FileLooksAreJitteredWithinTheirRangesOrReplaced) {
  scene::SceneRecord record;
  scene::ObjectSpec textured, plain;
  plain.color = {0.2, 0.4, 0.6};
  record.objects = {textured, plain};
  for (int i = 0; i < 200; ++i) {
    scene::PlacedInstance p;
    p.object = i % 2;
    record.instances.push_back(p);
  }
  ObjectLook look;
  look.parts.emplace_back();
  RenderSetup setup;
  setup.materials.file_hue_jitter = 0.05;
  setup.materials.file_saturation_jitter = 0.2;
  Rng rng(3);
  const RandomizedScene r = RandomizeScene(record, setup, nullptr, rng, {&look, nullptr});
  ASSERT_EQ(r.scene.instances.size(), 200u);
  float hue_lo = 1, hue_hi = -1;
  for (std::size_t i = 0; i < 200; ++i) {
    const SurfaceMaterial& m = r.scene.instances[i].material;
    if (i % 2) {
      EXPECT_EQ(m.look, nullptr);
      continue;
    }
    ASSERT_EQ(m.look, &look);
    EXPECT_LE(std::abs(m.jitter.hue_shift), 6 * 0.05f + 1e-6f);
    EXPECT_NEAR(m.jitter.saturation_scale, 1, 0.2 + 1e-6);
    EXPECT_NEAR(m.jitter.value_scale, 1, 0.1 + 1e-6);
    EXPECT_NEAR(m.jitter.roughness_scale, 1, 0.2 + 1e-6);
    EXPECT_EQ(m.jitter.metallic_offset, 0);  // the file's metallic (file_metallic_jitter 0)
    hue_lo = std::min(hue_lo, m.jitter.hue_shift);
    hue_hi = std::max(hue_hi, m.jitter.hue_shift);
  }
  EXPECT_LT(hue_lo, -0.2f);
  EXPECT_GT(hue_hi, 0.2f);

  setup.materials.file_replace_probability = 1;
  Rng rng2(3);
  const RandomizedScene replaced = RandomizeScene(record, setup, nullptr, rng2, {&look, nullptr});
  for (std::size_t i = 0; i < 200; i += 2) {
    EXPECT_EQ(replaced.scene.instances[i].material.look, nullptr);
    EXPECT_EQ(replaced.scene.instances[i].material.pattern, Pattern::kConstant);
  }
  // Without looks, the objects' draws are those of a scene that never had any.
  scene::SceneRecord only_plain = record;
  only_plain.objects = {plain};
  only_plain.instances.clear();
  for (int i = 0; i < 5; ++i) {
    scene::PlacedInstance p;
    p.object = 0;
    only_plain.instances.push_back(p);
  }
  Rng a(9), b(9);
  const RandomizedScene with = RandomizeScene(only_plain, setup, nullptr, a, {nullptr});
  const RandomizedScene without = RandomizeScene(only_plain, setup, nullptr, b);
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_EQ(with.scene.instances[i].material.color_a,
              without.scene.instances[i].material.color_a);
}

}  // namespace
}  // namespace cad2skill::render
