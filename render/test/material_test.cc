#include "render/material.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/io.h"
#include "tests/support/test_dir.h"

namespace cad2skill::render {
namespace {

using ::testing::HasSubstr;

class Textures : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_tex"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Asset(const std::string& name, bool opacity = false) {
    const auto d = dir_ / name;
    std::filesystem::create_directories(d);
    cv::imwrite((d / (name + "_Color.jpg")).string(),
                cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 128, 250)));
    cv::imwrite((d / (name + "_Roughness.jpg")).string(), cv::Mat(8, 8, CV_8UC1, cv::Scalar(128)));
    cv::imwrite((d / (name + "_NormalGL.png")).string(),
                cv::Mat(8, 8, CV_8UC3, cv::Scalar(255, 128, 128)));
    if (opacity) cv::imwrite((d / (name + "_Opacity.jpg")).string(), cv::Mat(8, 8, CV_8UC1));
  }
  std::filesystem::path dir_;
};

TEST_F(Textures, FindsUsableAssetsAndSkipsCutouts) {
  Asset("Bricks001");
  Asset("Fence002", true);
  std::filesystem::create_directories(dir_ / "Incomplete003");
  const auto assets = FindTextureAssets(dir_);
  ASSERT_EQ(assets.size(), 1u);
  const TextureSet t = LoadTextureSet(assets[0]);
  EXPECT_EQ(t.name, "Bricks001");
  // sRGB 250 (red in RGB order; OpenCV stores BGR) decodes to linear ~0.955.
  EXPECT_NEAR(t.color.at(0, 0, 0), 0.955f, 0.01f);
  EXPECT_NEAR(t.roughness.at(0, 0), 128.f / 255.f, 1e-3f);
  EXPECT_NEAR(t.normal.at(0, 0, 2), 1.f, 0.01f);  // flat normal map: (0.5, 0.5, 1)
  SurfaceMaterial m;
  m.pattern = Pattern::kTexture;
  m.texture = &t;
  const SurfacePoint sp = Evaluate(m, {0.3f, 0.7f});
  EXPECT_NEAR(sp.bsdf.roughness, 128.f / 255.f, 1e-3f);
  EXPECT_NEAR(sp.normal_tangent.z(), 1.f, 0.01f);
}

TEST_F(Textures, ErrorsNameTheFolderOrFile) {
  try {
    FindTextureAssets(dir_ / "missing");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("texture folder not found"));
  }
  Asset("Fence002", true);
  try {
    FindTextureAssets(dir_);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no usable texture assets"));
  }
  Asset("Broken004");
  WriteFileAtomic(dir_ / "Broken004" / "Broken004_Color.jpg", "not a jpeg");
  try {
    LoadTextureSet(dir_ / "Broken004");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("Broken004_Color.jpg: cannot decode image"));
  }
}

TEST(Procedural, EveryFamilyGivesValidParametersDeterministically) {
  for (const auto& name : ProceduralFamilyNames()) {
    Rng a(5), b(5);
    const SurfaceMaterial m = RandomProcedural(ParsePattern(name), a);
    const SurfaceMaterial m2 = RandomProcedural(ParsePattern(name), b);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2f uv(0.013f * i, -0.021f * i);
      const SurfacePoint p = Evaluate(m, uv);
      EXPECT_EQ(p.bsdf.base_color, Evaluate(m2, uv).bsdf.base_color);
      EXPECT_GE(p.bsdf.base_color.minCoeff(), 0.f) << name;
      EXPECT_LE(p.bsdf.base_color.maxCoeff(), 1.f) << name;
      EXPECT_GE(p.bsdf.roughness, 0.f);
      EXPECT_LE(p.bsdf.roughness, 1.f);
      EXPECT_NEAR(p.normal_tangent.norm(), 1.f, 1e-5f);
      EXPECT_GT(p.normal_tangent.z(), 0.f);
    }
  }
  EXPECT_THROW(ParsePattern("marble"), Error);
}

}  // namespace
}  // namespace cad2skill::render
