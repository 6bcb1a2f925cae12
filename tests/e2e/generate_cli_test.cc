// End-to-end: `generate`, sharded runs, a killed and resumed run, `finalize`, `export`.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/io.h"
#include "dataset/generate.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_dir.h"
#include "tests/support/textured_part.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using Result = testing::CliResult;

class GenerateCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_gen"); }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) { return testing::RunCli(dir_, args); }
  static std::string Tiny(int scenes) {
    return fmt::format(
        "generate --config {}/configs/paper.yaml --set drop.max_time_s=4 "
        "--set camera.min_visible_instances=1 --scenes {} --views 2 --spp 2 "
        "--size 80x60 ",
        CAD2SKILL_SOURCE_DIR, scenes);
  }
  // Every file under `root` (relative path -> bytes).
  static std::map<std::string, std::string> Tree(const fs::path& root) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = ReadFile(e.path());
    }
    return files;
  }
  static void ExpectSameTree(const fs::path& a, const fs::path& b) {
    const auto ta = Tree(a), tb = Tree(b);
    ASSERT_EQ(ta.size(), tb.size());
    for (const auto& [name, bytes] : ta) {
      ASSERT_TRUE(tb.contains(name)) << name;
      // Scene files name their meshes by absolute path and folders differ only in `out`.
      EXPECT_TRUE(bytes == tb.at(name)) << name;
    }
  }

  fs::path dir_;
};

TEST_F(GenerateCli, OneShardAndThreeShardsGiveTheSameDataset) {
  const auto one = dir_ / "one", three = dir_ / "three";
  Result r = Run(Tiny(4) + "--out " + one.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("dataset: " + one.string() + "/data.yaml"));
  for (int i = 0; i < 3; ++i) {
    r = Run(Tiny(4) + fmt::format("--shard {}/3 --out ", i) + three.string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr(fmt::format("shard {}/3 done", i)));
    if (i < 2) {
      const Result early = Run("finalize " + three.string());
      EXPECT_EQ(early.code, 1);
      EXPECT_THAT(early.err, HasSubstr("scenes are not finished"));
    }
  }
  // A killed writer's temporary goes; a user's file that merely contains ".tmp-" stays.
  WriteFileAtomic(three / "meta" / "000000.json.tmp-4242", "{");
  WriteFileAtomic(three / "report.tmp-2024-draft.txt", "mine");
  ASSERT_EQ(Run("finalize " + three.string()).code, 0);
  EXPECT_FALSE(fs::exists(three / "meta" / "000000.json.tmp-4242"));
  EXPECT_EQ(ReadFile(three / "report.tmp-2024-draft.txt"), "mine");
  fs::remove(three / "report.tmp-2024-draft.txt");
  ExpectSameTree(one, three);
  // The split keeps scenes whole: every image of a scene is in the split of its meta file.
  int val = 0;
  for (const auto& e : fs::directory_iterator(one / "images" / "val")) {
    ++val;
    const std::string scene = e.path().filename().string().substr(0, 6);
    EXPECT_THAT(ReadFile(one / "meta" / (scene + ".json")), HasSubstr("\"split\": \"val\""));
  }
  EXPECT_EQ(val, 2);  // round(4 * 0.2) = 1 scene of 2 views
}

TEST_F(GenerateCli, AKilledRunResumesToTheSameDataset) {
  const auto whole = dir_ / "whole", killed = dir_ / "killed";
  ASSERT_EQ(Run(Tiny(3) + "--out " + whole.string()).code, 0);
  // Start a run, kill it once the first scene is done, then run it again to the end.
  const std::string cmd = std::string(CAD2SKILL_BINARY) + " " + Tiny(3) + "--out " +
                          killed.string() + " >/dev/null 2>&1 & echo $! > " +
                          (dir_ / "pid").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const int pid = std::stoi(ReadFile(dir_ / "pid"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(killed / "meta" / "000000.json") &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(fs::exists(killed / "data.yaml"));
  const Result r = Run(Tiny(3) + "--out " + killed.string());
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectSameTree(whole, killed);
}

TEST_F(GenerateCli, SigtermStopsCleanlyAndTheRunResumes) {
  const auto whole = dir_ / "whole", stopped = dir_ / "stopped";
  ASSERT_EQ(Run(Tiny(3) + "--out " + whole.string()).code, 0);
  // The binary in the background, its pid and then its exit status written by the shell.
  const std::string cmd = fmt::format(
      "sh -c '{} {}--out {} 2> {} & echo $! > {}; wait $!; echo $? > {}' >/dev/null 2>&1 &",
      CAD2SKILL_BINARY, Tiny(3), stopped.string(), (dir_ / "err").string(), (dir_ / "pid").string(),
      (dir_ / "rc").string());
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(stopped / "meta" / "000000.json") && !fs::exists(dir_ / "rc") &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_FALSE(fs::exists(dir_ / "rc")) << "finished before the signal";
  ::kill(std::stoi(ReadFile(dir_ / "pid")), SIGTERM);
  while (!fs::exists(dir_ / "rc") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the shell's write
  EXPECT_EQ(std::stoi(ReadFile(dir_ / "rc")), 143);
  EXPECT_THAT(ReadFile(dir_ / "err"), HasSubstr("cad2skill: stopped by SIGTERM"));
  EXPECT_FALSE(fs::exists(stopped / "data.yaml"));
  for (const auto& e : fs::recursive_directory_iterator(stopped))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  const Result r = Run(Tiny(3) + "--out " + stopped.string());
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectSameTree(whole, stopped);
}

TEST_F(GenerateCli, ExportFromBopRecoversTheLabels) {
  const auto gen = dir_ / "gen", exported = dir_ / "exported";
  ASSERT_EQ(Run(Tiny(2) + "--out " + gen.string()).code, 0);
  const Result r =
      Run("export --from bop " + (gen / "bop").string() + " --out " + exported.string() +
          " --names grayBox,blueBox,cuboid,parallelogram,star,octagon --seed 1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadFile(gen / "data.yaml"), ReadFile(exported / "data.yaml"));
  for (const auto& e : fs::recursive_directory_iterator(gen / "labels")) {
    if (!e.is_regular_file()) continue;
    const auto rel = fs::relative(e.path(), gen);
    EXPECT_EQ(ReadFile(e.path()), ReadFile(exported / rel)) << rel;
  }
}

TEST_F(GenerateCli, RasterRendererGivesALabelledDatasetWithTheSameBytesTwice) {
  for (const char* name : {"a", "b"}) {
    const Result r =
        Run(Tiny(1) + fmt::format("--renderer raster --out {}", (dir_ / name).string()));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
  }
  ExpectSameTree(dir_ / "a", dir_ / "b");
  const std::string manifest = ReadFile(dir_ / "a" / "manifest.json");
  EXPECT_THAT(manifest, HasSubstr("\"renderer\": \"raster\""));
  int labels = 0, lines = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "a" / "labels")) {
    if (e.path().extension() != ".txt") continue;
    ++labels;
    const std::string text = ReadFile(e.path());
    lines += static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  }
  EXPECT_EQ(labels, 2);
  EXPECT_GT(lines, 2);
  EXPECT_NE(Run(Tiny(1) + "--renderer opengl --out " + (dir_ / "c").string()).code, 0);
}

// A distractor is dropped and rendered (in the BOP ground truth, after the classes' obj_ids)
// but has no class: not in `names`, never in a label file, not in the scenes' meta.
TEST_F(GenerateCli, DistractorsAreRenderedButNeverLabelled) {
  const std::string src = CAD2SKILL_SOURCE_DIR;
  WriteFileAtomic(dir_ / "d.yaml",
                  fmt::format("seed: 3\n"
                              "objects:\n"
                              "  - {{name: star, mesh: {0}/assets/objects/star.obj, distractor: "
                              "true, instances: 5,\n"
                              "     color: [0.6, 0.06, 0.06], color_to: [0.03, 0.027, 0.027], "
                              "random_hue: true}}\n"
                              "  - {{name: cuboid, mesh: {0}/assets/objects/cuboid.obj, "
                              "instances: 5}}\n",
                              src));
  const Result r = Run(fmt::format(
      "generate --config {} --set drop.max_time_s=4 --set camera.min_visible_instances=1 "
      "--scenes 2 --views 3 --size 96x72 --renderer raster --out {}",
      (dir_ / "d.yaml").string(), (dir_ / "out").string()));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const std::string data = ReadFile(dir_ / "out" / "data.yaml");
  EXPECT_THAT(data, HasSubstr("names:\n  0: cuboid\n"));
  EXPECT_THAT(data, ::testing::Not(HasSubstr("star")));
  int lines = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "out" / "labels")) {
    if (e.path().extension() != ".txt") continue;
    std::istringstream in(ReadFile(e.path()));
    for (std::string line; std::getline(in, line); ++lines)
      EXPECT_EQ(line.substr(0, 2), "0 ") << e.path() << ": " << line;
  }
  EXPECT_GT(lines, 3);
  int distractors_visible = 0;
  for (const char* scene : {"000000", "000001"}) {
    const std::string gt = ReadFile(dir_ / "out" / "bop" / scene / "scene_gt.json");
    EXPECT_THAT(gt, HasSubstr("\"obj_id\": 1"));
    EXPECT_THAT(gt, HasSubstr("\"obj_id\": 2"));  // the distractor, rendered
    EXPECT_THAT(ReadFile(dir_ / "out" / "meta" / (std::string(scene) + ".json")),
                ::testing::Not(HasSubstr("\"obj_id\": 2")));
    const std::string scene_file =
        ReadFile(dir_ / "out" / "scenes" / fmt::format("scene_{}.json", std::string(scene + 2)));
    EXPECT_THAT(scene_file, HasSubstr("\"distractor\": true"));
    // Its pixels: the distractor's instances are seen in some view.
    const auto gts = nlohmann::json::parse(gt);
    const auto infos =
        nlohmann::json::parse(ReadFile(dir_ / "out" / "bop" / scene / "scene_gt_info.json"));
    for (const auto& [view, list] : gts.items()) {
      for (std::size_t k = 0; k < list.size(); ++k) {
        if (list[k]["obj_id"] == 2)
          distractors_visible += infos[view][k]["px_count_visib"].get<int>() > 0;
      }
    }
  }
  EXPECT_GT(distractors_visible, 0);
}

// The textured sample part (OBJ + MTL + PNG and GLB, no colour in the config) is drawn with
// its texture by both renderers: inside its visible masks the image shows the label's colours
// (a red band, a light and a brown checker), where the same part in its config colour is flat.
TEST_F(GenerateCli, ATexturedPartIsRenderedWithItsTexture) {
  const Mesh box = testing::TexturedBox({0.06f, 0.04f, 0.03f});
  const cv::Mat label = testing::LabelTexture(128, 8);
  testing::WriteTexturedObj(dir_, "box", box, label);
  testing::GlbMaterial glb;
  glb.base_color_texture = label;
  testing::WriteGlb(dir_ / "box.glb", box, glb);
  const auto config = [&](const std::string& extra) {
    const auto file = dir_ / fmt::format("t{}.yaml", extra.size());
    WriteFileAtomic(file,
                    fmt::format("seed: 4\n"
                                "objects:\n"
                                "  - {{name: obj_box, mesh: box.obj, instances: 3{0}}}\n"
                                "  - {{name: glb_box, mesh: box.glb, unit: m, instances: 3{0}}}\n"
                                "lights: {{ceiling_strength: 5}}\n",
                                extra));
    return file;
  };
  // Over the visible masks: the fraction of pixels where blue leads red by 40 grey levels (the
  // label's brown-blue cells; the flat colour [0.6, 0.4, 0.3] is red-led).
  const auto blue_led = [&](const fs::path& out) {
    int pixels = 0, blue = 0;
    for (const auto& e : fs::directory_iterator(out / "bop" / "000000" / "mask_visib")) {
      const cv::Mat mask = cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE);
      const std::string stem = e.path().stem().string();  // VIEW_INSTANCE
      const auto rgb_file = out / "bop" / "000000" / "rgb" / (stem.substr(0, 6) + ".png");
      const cv::Mat rgb = cv::imread(rgb_file.string(), cv::IMREAD_COLOR);
      if (mask.empty() || rgb.empty()) continue;
      for (int y = 0; y < mask.rows; ++y)
        for (int x = 0; x < mask.cols; ++x)
          if (mask.at<std::uint8_t>(y, x)) {
            const cv::Vec3b c = rgb.at<cv::Vec3b>(y, x);  // B, G, R
            ++pixels;
            blue += c[0] > c[2] + 40;
          }
    }
    return pixels > 200 ? static_cast<double>(blue) / pixels : -1.0;
  };
  for (const char* renderer : {"raster", "pathtrace"}) {
    SCOPED_TRACE(renderer);
    const auto textured = dir_ / fmt::format("textured_{}", renderer);
    const auto flat = dir_ / fmt::format("flat_{}", renderer);
    Result r = Run(fmt::format(
        "generate --config {} --set drop.max_time_s=4 --set camera.min_visible_instances=1 "
        "--set render.image_format=png --scenes 1 --views 2 --spp 4 --size 320x240 "
        "--renderer {} --out {}",
        config("").string(), renderer, textured.string()));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    r = Run(fmt::format(
        "generate --config {} --set drop.max_time_s=4 --set camera.min_visible_instances=1 "
        "--set render.image_format=png --scenes 1 --views 2 --spp 4 --size 320x240 "
        "--renderer {} --out {}",
        config(", color: [0.6, 0.4, 0.3]").string(), renderer, flat.string()));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    const double t = blue_led(textured), f = blue_led(flat);
    ASSERT_GE(t, 0);
    ASSERT_GE(f, 0);
    // About half the label is its brown-blue cells; shading (a bluish room seen in a glossy
    // part) turns few of the flat part's red-led pixels blue-led.
    EXPECT_GT(t, 0.15) << "textured " << t << ", flat " << f;
    EXPECT_LT(f, 0.05) << "textured " << t << ", flat " << f;
    // The scene records keep where the look came from, and the report has its samples.
    EXPECT_THAT(ReadFile(flat / "scenes" / "scene_0000.json"),
                HasSubstr("\"appearance\": \"color\""));
    EXPECT_THAT(ReadFile(textured / "scenes" / "scene_0000.json"),
                ::testing::Not(HasSubstr("\"appearance\"")));
    EXPECT_TRUE(fs::exists(textured / "report" / "samples"));
  }
  // A texture that is gone is an error naming the object, the material and the file.
  fs::remove(dir_ / "box_color.png");
  const Result r = Run(
      fmt::format("generate --config {} --set drop.max_time_s=4 --scenes 1 --views 1 --size 80x60 "
                  "--renderer raster --out {}",
                  config("").string(), (dir_ / "gone").string()));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("object 'obj_box'"));
  EXPECT_THAT(r.err, HasSubstr("material 'label'"));
  EXPECT_THAT(r.err, HasSubstr("box_color.png"));
}

TEST_F(GenerateCli, ARunResumesOnlyIntoAFolderWithItsOwnSettings) {
  const auto out = dir_ / "one";
  ASSERT_EQ(Run(Tiny(1) + "--out " + out.string()).code, 0);
  const std::string manifest = ReadFile(out / "manifest.json");
  // Another seed (through the config) or another scene count (it moves the split): refused,
  // naming what differs; the
  // folder's record is not rewritten to claim the new settings.
  Result r = Run(Tiny(1) + "--set seed=5 --out " + out.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("made by a run with other settings. Differing: seed: 1 in the "
                               "folder, 5 now; config_hash:"));
  EXPECT_THAT(r.err, HasSubstr("config line 1: 'seed: 1' in the folder, 'seed: 5' now"));
  r = Run(Tiny(2) + "--out " + out.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("scenes: 1 in the folder, 2 now"));
  EXPECT_EQ(ReadFile(out / "manifest.json"), manifest);
  // The same settings resume (nothing to do).
  r = Run(Tiny(1) + "--out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadFile(out / "manifest.json"), manifest);
}

TEST_F(GenerateCli, BadInput) {
  Result r = Run(Tiny(1) + "--out /proc/cad2skill_cannot_write");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("/proc/cad2skill_cannot_write"));
  r = Run(Tiny(1) + "--shard 3/2 --out " + (dir_ / "x").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("shard 3 of 2 is out of range"));
  r = Run("export --from coco " + dir_.string() + " --out " + (dir_ / "y").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("only 'bop' is supported"));
  r = Run("finalize " + (dir_ / "nothing").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("manifest.json: missing: not a folder `generate` wrote"));
}

}  // namespace
}  // namespace cad2skill
