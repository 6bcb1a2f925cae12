#include "train_export/yolo_dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "annotate/obb.h"
#include "core/error.h"
#include "core/io.h"
#include "render/image_io.h"
#include "tests/support/test_dir.h"
#include "train_export/bop.h"
#include "train_export/bop_json.h"

namespace cad2skill::train_export {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(Split, KeepsScenesWholeWithTheExactFraction) {
  int val = 0;
  for (int s = 0; s < 750; ++s) val += IsValScene(1, s, 750, 0.2);
  EXPECT_EQ(val, 150);  // 3750 of 18750 images at 25 views
  int other = 0;
  for (int s = 0; s < 750; ++s) other += IsValScene(1, s, 750, 0.2) != IsValScene(2, s, 750, 0.2);
  EXPECT_GT(other, 0);                     // the seed chooses which
  EXPECT_FALSE(IsValScene(1, 0, 1, 0.2));  // round(0.2) = 0 validation scenes
  // Two to four scenes at 0.2: one validation scene, not round(0.4) = 0 (an empty val split that
  // Ultralytics refuses); 0.9 of two: still one training scene.
  for (const double f : {0.2, 0.9})
    for (int n = 2; n <= 4; ++n) {
      int v = 0;
      for (int s = 0; s < n; ++s) v += IsValScene(7, s, n, f);
      EXPECT_EQ(v, f < 0.5 ? 1 : n - 1) << n << " scenes, fraction " << f;
    }
  EXPECT_FALSE(IsValScene(1, 0, 2, 0.0));  // no validation asked for: none
}

class Bop : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = cad2skill::testing::FreshTestDir("cad2skill_bop", /*create=*/false);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A BOP scene of one 64 x 48 view with two instances: a 10 x 5 block and one barely visible.
  fs::path MakeScene(const std::string& name) {
    const fs::path s = dir_ / "bop" / name;
    render::WriteColor(Image<float>(64, 48, 3, 0.5f), s / "rgb" / "000000.jpg");
    Image<std::uint8_t> a(64, 48, 1, 0), b(64, 48, 1, 0);
    for (int y = 5; y < 10; ++y)
      for (int x = 10; x < 20; ++x) a.at(x, y) = 255;
    b.at(40, 40) = 255;
    render::WriteMask(a, s / "mask_visib" / "000000_000000.png");
    render::WriteMask(b, s / "mask_visib" / "000000_000001.png");
    WriteFileAtomic(s / "scene_camera.json",
                    R"({"0": {"cam_K": [100, 0, 32, 0, 100, 24, 0, 0, 1], "depth_scale": 0.1}})");
    WriteFileAtomic(s / "scene_gt.json", R"({"0": [{"obj_id": 3}, {"obj_id": 1}]})");
    WriteFileAtomic(s / "scene_gt_info.json",
                    R"({"0": [{"px_count_visib": 50, "visib_fract": 0.9},)"
                    R"( {"px_count_visib": 1, "visib_fract": 0.01}]})");
    return s;
  }
  fs::path dir_;
};

TEST_F(Bop, ConvertsAScene) {
  const fs::path scene = MakeScene("000000");
  const fs::path out = dir_ / "yolo";
  const auto r = ConvertBopScene(scene, 7, "val", {{1, 0}, {3, 2}}, LabelConfig{}, out);
  EXPECT_EQ(r.images, 1);
  EXPECT_EQ(r.labels, 1);
  EXPECT_EQ(r.skipped_instances, 1);
  EXPECT_TRUE(fs::exists(out / "images/val/000007_000000.jpg"));
  const std::string labels = ReadFile(out / "labels/val/000007_000000.txt");
  const auto l = annotate::ParseYoloObbLine(labels.substr(0, labels.find('\n')), "t");
  EXPECT_EQ(l.class_id, 2);
  double xmin = 1, xmax = 0;
  for (const auto& c : l.corners) {
    xmin = std::min(xmin, c.x());
    xmax = std::max(xmax, c.x());
  }
  EXPECT_NEAR(xmin * 64, 10, 1e-3);
  EXPECT_NEAR(xmax * 64, 20, 1e-3);
  EXPECT_TRUE(fs::exists(MetaFile(out, 7)));
}

TEST_F(Bop, ExportWritesDataYamlAndAReport) {
  MakeScene("000000");
  MakeScene("000001");
  MakeScene("000002");
  const fs::path out = dir_ / "yolo";
  LabelConfig cfg;
  cfg.val_fraction = 0.34;
  const auto s = ExportFromBop(dir_ / "bop", out, {"a", "b", "c"}, cfg, 1);
  EXPECT_EQ(s.scenes, 3);
  EXPECT_EQ(s.train_images + s.val_images, 3);
  EXPECT_EQ(s.val_images, 1);
  const std::string yaml = ReadFile(out / "data.yaml");
  EXPECT_THAT(yaml, HasSubstr("train: images/train\nval: images/val\n"));
  EXPECT_THAT(yaml, HasSubstr("names:\n  0: a\n  1: b\n  2: c\n"));
  EXPECT_THAT(yaml, ::testing::Not(HasSubstr("path:")));
  EXPECT_TRUE(fs::exists(out / "report/class_histogram.png"));
  EXPECT_TRUE(fs::exists(out / "report/stats.json"));
  EXPECT_EQ(s.instances_per_class, (std::vector<int>{0, 0, 3}));
  // DOTA: pixel corners, the class name, difficulty 0.
  cfg.dota = true;
  ExportFromBop(dir_ / "bop", dir_ / "dota", {"a", "b", "c"}, cfg, 1);
  bool found = false;
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "dota" / "labels_dota")) {
    if (!e.is_regular_file()) continue;
    const std::string text = ReadFile(e.path());
    EXPECT_THAT(text, ::testing::EndsWith(" c 0\n"));
    EXPECT_THAT(text, ::testing::StartsWith("10.00 5.00 20.00 5.00 20.00 10.00 10.00 10.00"));
    found = true;
  }
  EXPECT_TRUE(found);
  // Default names from the obj_ids seen.
  const auto s2 = ExportFromBop(dir_ / "bop", dir_ / "yolo2", {}, cfg, 1);
  EXPECT_THAT(ReadFile(dir_ / "yolo2/data.yaml"), HasSubstr("0: obj_000001\n  1: obj_000003"));
  EXPECT_EQ(s2.instances_per_class, (std::vector<int>{0, 3}));
}

TEST_F(Bop, ErrorsNameTheProblem) {
  try {
    ExportFromBop(dir_ / "none", dir_ / "o", {}, {}, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("BOP folder not found"));
  }
  MakeScene("000000");
  try {
    ExportFromBop(dir_ / "bop", dir_ / "o", {"only_one"}, {}, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("obj_id 3 has no name (1 names given)"));
  }
  WriteFileAtomic(dir_ / "bop/000000/scene_gt_info.json", "{\"0\": [");
  try {
    ExportFromBop(dir_ / "bop", dir_ / "o2", {}, {}, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("scene_gt_info.json: not valid JSON"));
  }
  try {
    Finalize(dir_ / "o3", {"a"}, 2);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 of 2 scenes are not finished (e.g. 0, 1)"));
  }
}

// The masks are decoded on all cores, the errors still raised in the instances' order: a mask
// that does not decode is named; an earlier instance's unknown class comes before a later one's
// broken mask.
TEST_F(Bop, AMaskThatDoesNotDecodeIsNamedInTheInstancesOrder) {
  const fs::path scene = MakeScene("000000");
  WriteFileAtomic(scene / "mask_visib" / "000000_000000.png", "not a png");
  try {
    ConvertBopScene(scene, 0, "train", {{1, 0}, {3, 2}}, LabelConfig{}, dir_ / "yolo");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("000000_000000.png"));
  }
  // Instance 0's class unknown, instance 1's mask (labelled now) broken: instance 0 first.
  render::WriteMask(Image<std::uint8_t>(64, 48, 1, 255),
                    scene / "mask_visib" / "000000_000000.png");
  WriteFileAtomic(scene / "mask_visib" / "000000_000001.png", "not a png");
  WriteFileAtomic(scene / "scene_gt.json", R"({"0": [{"obj_id": 5}, {"obj_id": 3}]})");
  WriteFileAtomic(scene / "scene_gt_info.json",
                  R"({"0": [{"px_count_visib": 50, "visib_fract": 0.9},)"
                  R"( {"px_count_visib": 50, "visib_fract": 0.9}]})");
  try {
    ConvertBopScene(scene, 0, "train", {{1, 0}, {3, 2}}, LabelConfig{}, dir_ / "yolo");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("obj_id 5 has no class"));
  }
}

// The BOP writer and reader share one definition: what SceneJson writes reads back as the same
// camera and pose; a damaged pose is an Error naming the file and the key.
TEST(BopFormat, WhatIsWrittenReadsBack) {
  bop::View view;
  view.intrinsics = {64, 48, 50.0, 51.0, 31.5, 23.5};
  view.camera_from_world.translation() = Eigen::Vector3d(0.1, -0.2, 0.9);
  bop::Instance inst;
  inst.camera_from_object = Pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  inst.camera_from_object.translation() = Eigen::Vector3d(0.01, 0.02, 0.5);
  inst.obj_id = 3;
  Image<std::uint8_t> mask(64, 48, 1, 0);
  for (int y = 10; y < 15; ++y)
    for (int x = 20; x < 30; ++x) mask.at(x, y) = 255;
  inst.bbox_visib = bop::MaskBox(mask);
  EXPECT_EQ(inst.bbox_visib, (std::array<int, 4>{20, 10, 10, 5}));
  EXPECT_EQ(bop::MaskBox(Image<std::uint8_t>(4, 4, 1, 0)), (std::array<int, 4>{-1, -1, -1, -1}));
  inst.px_count_visib = 50;
  inst.amodal = true;
  inst.px_count_all = 100;
  view.instances = {inst};
  const bop::SceneFiles files = bop::SceneJson({view, view});
  const auto cameras = nlohmann::ordered_json::parse(files.camera);
  const auto gts = nlohmann::ordered_json::parse(files.gt);
  const auto infos = nlohmann::ordered_json::parse(files.gt_info);
  ASSERT_TRUE(cameras.contains("1"));
  const CameraIntrinsics k = bop::ReadIntrinsics(cameras["1"], "scene_camera.json");
  EXPECT_EQ(k.fx, 50.0);
  EXPECT_EQ(k.fy, 51.0);
  EXPECT_EQ(k.cx, 31.5);
  EXPECT_EQ(k.cy, 23.5);
  const Pose back = bop::ReadCameraFromObject(gts["0"][0], "scene_gt.json");
  EXPECT_TRUE(back.isApprox(inst.camera_from_object, 1e-12));
  EXPECT_EQ(gts["0"][0]["obj_id"], 3);
  EXPECT_DOUBLE_EQ(infos["0"][0]["visib_fract"].get<double>(), 0.5);
  EXPECT_EQ(bop::MaskName(2, 7), "000002_000007.png");

  auto damaged = gts["0"][0];
  damaged["cam_R_m2c"] = {1.0};
  try {
    bop::ReadCameraFromObject(damaged, "scene_gt.json");
    FAIL() << "a 1-element rotation was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("scene_gt.json: key 'cam_R_m2c': expected 9 finite numbers"));
  }
  damaged.erase("cam_t_m2c");
  EXPECT_THROW(bop::ReadCameraFromObject(damaged, "scene_gt.json"), Error);
}

}  // namespace
}  // namespace cad2skill::train_export
