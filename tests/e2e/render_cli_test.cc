// End-to-end: `drop` then `render` as a user runs them, on tiny images.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/io.h"
#include "render/image_io.h"
#include "scene/scene_record.h"
#include "tests/support/cli_runner.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using Result = testing::CliResult;

class RenderCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs these tests in parallel processes.
    dir_ = fs::temp_directory_path() / fmt::format("cad2skill_e2e_render_{}", ::getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const Result r = Run("drop --config " + Paper() + " --set drop.max_time_s=4 --scenes 1 --out " +
                         (dir_ / "drop").string());
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static Result Run(const std::string& args) { return testing::RunCli(dir_, args); }
  static std::string Paper() { return std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml"; }
  static std::string Scene() { return (dir_ / "drop" / "scene_0000.json").string(); }
  static std::string Tiny() {
    return " --config " + Paper() +
           " --size 80x60 --spp 2 --views 2 --set camera.min_visible_instances=1 ";
  }

  static fs::path dir_;
};

fs::path RenderCli::dir_;

TEST_F(RenderCli, WritesTheBopLayoutWithConsistentPosesDepthAndMasks) {
  const auto out = dir_ / "render_a";
  const Result r = Run("render --scene " + Scene() + Tiny() + "--out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("2 image(s) of 1 scene(s)"));
  const auto scene_dir = out / "000000";
  for (const char* f : {"rgb/000000.jpg", "rgb/000001.jpg", "depth/000001.png", "scene_camera.json",
                        "scene_gt.json", "scene_gt_info.json"}) {
    EXPECT_TRUE(fs::exists(scene_dir / f)) << f;
  }
  const auto record = scene::ReadSceneFile(Scene());
  const auto cameras = nlohmann::json::parse(ReadFile(scene_dir / "scene_camera.json"));
  const auto gts = nlohmann::json::parse(ReadFile(scene_dir / "scene_gt.json"));
  const auto infos = nlohmann::json::parse(ReadFile(scene_dir / "scene_gt_info.json"));
  ASSERT_EQ(gts["0"].size(), record.instances.size());
  // camera_from_object = camera_from_world * world_from_object, in BOP's millimetres.
  const auto& cam = cameras["0"];
  Eigen::Matrix3d r_cw;
  for (int i = 0; i < 9; ++i) r_cw(i / 3, i % 3) = cam["cam_R_w2c"][i];
  const Eigen::Vector3d t_cw(cam["cam_t_w2c"][0], cam["cam_t_w2c"][1], cam["cam_t_w2c"][2]);
  int seen = 0;
  for (std::size_t k = 0; k < record.instances.size(); ++k) {
    const auto& gt = gts["0"][k];
    const Pose& wo = record.instances[k].world_from_object;
    const Eigen::Vector3d expected = r_cw * wo.translation() * 1000.0 + t_cw;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(gt["cam_t_m2c"][i].get<double>(), expected[i], 1e-6);
    EXPECT_EQ(gt["obj_id"].get<int>(), record.instances[k].object + 1);
    const auto& info = infos["0"][k];
    const int visib = info["px_count_visib"], all = info["px_count_all"];
    EXPECT_LE(visib, all);
    if (visib > 0) {
      ++seen;
      EXPECT_GT(info["visib_fract"].get<double>(), 0.0);
      const auto mask =
          render::ReadMask(scene_dir / "mask_visib" / fmt::format("000000_{:06d}.png", k));
      int count = 0;
      for (std::size_t p = 0; p < mask.size(); ++p) count += mask.data()[p] > 0;
      EXPECT_EQ(count, visib);
    }
  }
  EXPECT_GE(seen, 1);
  // Depth: the 16-bit PNG in units of depth_scale mm; a few valid pixels at plausible range.
  const auto depth = render::ReadU16(scene_dir / "depth" / "000000.png");
  EXPECT_EQ(depth.width(), 80);
  const double scale_mm = cam["depth_scale"];
  const double centre_m = depth.at(40, 30) * scale_mm / 1000.0;
  EXPECT_GT(centre_m, 0.2);
  EXPECT_LT(centre_m, 2.0);
}

TEST_F(RenderCli, SameInputsGiveTheSameBytesAndARerunResumes) {
  const auto a = dir_ / "render_b", b = dir_ / "render_c";
  ASSERT_EQ(Run("render --scene " + Scene() + Tiny() + "--out " + a.string()).code, 0);
  ASSERT_EQ(Run("render --scene " + Scene() + Tiny() + "--out " + b.string()).code, 0);
  for (const char* f :
       {"rgb/000001.jpg", "depth/000000.png", "scene_gt_info.json", "mask/000001_000000.png"}) {
    EXPECT_EQ(ReadFile(a / "000000" / f), ReadFile(b / "000000" / f)) << f;
  }
  const Result again = Run("render --scene " + Scene() + Tiny() + "--out " + a.string());
  EXPECT_THAT(again.out, HasSubstr("(1 scene(s) already there)"));
}

TEST_F(RenderCli, BadInputIsReportedClearly) {
  fs::create_directories(dir_ / "textures" / "Fence001");
  Result r = Run("render --scene " + Scene() + Tiny() + "--set materials.textures_dir=" +
                 (dir_ / "textures").string() + " --out " + (dir_ / "bad1").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("no usable texture assets"));
  r = Run("render --scene " + Scene() + " --config " + Paper() +
          " --size 80x60 --spp 1 --views 1 --set camera.min_visible_instances=500 --set "
          "camera.max_tries=5 --out " +
          (dir_ / "bad2").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("view 0: no camera view found after 5 tries"));
  EXPECT_FALSE(fs::exists(dir_ / "bad2" / "000000" / "scene_gt_info.json"));
  r = Run("render --scene " + Scene() + " --size 80by60 --out " + (dir_ / "bad3").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--size: expected WxH"));
  WriteFileAtomic(dir_ / "broken.json", "{\"format\": \"cad2skill.scene/1\"}");
  r = Run("render --scene " + (dir_ / "broken.json").string() + " --out " +
          (dir_ / "bad4").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("broken.json: missing key 'scene'"));
}

}  // namespace
}  // namespace cad2skill
