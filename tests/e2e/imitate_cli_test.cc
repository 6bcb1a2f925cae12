// End-to-end: simulate-demo -> imitate (truth labels as detections, 20% dropped) -> plan, and
// the steps alone on CSV input (segment, dmp fit / rollout), with bad input through the CLI.
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/io.h"
#include "detect/onnx_builder.h"
#include "tests/support/cli_runner.h"
#include "tests/support/onnx_models.h"
#include "tests/support/test_dir.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// ctest runs every test in its own process, so each makes the recording it needs.
class ImitateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = new fs::path(cad2skill::testing::FreshTestDir("cad2skill_e2e_imitate"));
  }
  void TearDown() override {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static void Simulate(const std::string& extra) {
    const auto r = Run(fmt::format("simulate-demo --config {}/configs/demo_paper.yaml {} --out {}",
                                   CAD2SKILL_SOURCE_DIR, extra, Demo()));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static testing::CliResult Run(const std::string& args) { return testing::RunCli(*dir_, args); }
  static std::string Demo() { return (*dir_ / "demo").string(); }
  static std::string Imitated() { return (*dir_ / "imitate").string(); }
  static fs::path* dir_;
};
fs::path* ImitateCli::dir_ = nullptr;

TEST_F(ImitateCli, RecordingToTaskToRobotProgramAndTheStepsAlone) {
  Simulate("--size 320x180");
  auto r =
      Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml "
                      "--drop-detections 0.2 --seed 5 --truth {0}/truth/events.json --out {1}",
                      Demo(), Imitated()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("task: 4 pick-and-place action(s)"));
  EXPECT_THAT(r.out, HasSubstr("truth: order correct"));
  EXPECT_THAT(r.out, HasSubstr("reach    cuboid"));
  EXPECT_THAT(ReadFile(*dir_ / "imitate" / "evaluation.json"),
              HasSubstr("\"order_correct\": true"));
  EXPECT_THAT(ReadFile(*dir_ / "imitate" / "summary.md"), HasSubstr("| hand |"));
  // The one-off jumps each track refused: counted per class, flagged per row.
  {
    const auto rates = nlohmann::json::parse(ReadFile(*dir_ / "imitate" / "detection_rates.json"));
    int refused = 0;
    for (const auto& c : rates["classes"]) {
      const fs::path csv =
          *dir_ / "imitate" / "trajectories" / fmt::format("{}.csv", c["name"].get<std::string>());
      if (!fs::exists(csv)) continue;
      const std::string text = ReadFile(csv);
      int rows = 0;
      for (std::size_t at = text.find(",outlier\n"); at != std::string::npos;
           at = text.find(",outlier\n", at + 1))
        ++rows;
      EXPECT_EQ(c["outlier_frames"].get<int>(), rows) << c["name"];
      refused += rows;
    }
    EXPECT_GT(refused, 0);  // the truth's hand box reads the background behind it in places
  }
  // The hand with no model: the RGB-D foreground of the same recording (the sleeved forearm
  // enters from the border), the pieces from their labels.
  r = Run(fmt::format(
      "imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml --hand auto "
      "--fixtures grayBox,blueBox --truth {0}/truth/events.json --out {1}/auto",
      Demo(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("truth: order correct"));
  EXPECT_THAT(ReadFile(*dir_ / "auto" / "summary.md"), HasSubstr("the hand from foreground"));
  {
    const auto e = nlohmann::json::parse(ReadFile(*dir_ / "auto" / "evaluation.json"));
    EXPECT_GT(e["hand_frames_compared"].get<int>(), 300);
    EXPECT_LT(e["hand_median_error_m"].get<double>(), 0.04);
    EXPECT_LE(e["max_grasp_error_frames"].get<int>(), 15);
    EXPECT_GE(e["min_coverage"].get<double>(), 0.95);
  }
  // A hand model that always sees the hand in the top-left corner: the foreground disagrees in
  // every frame with an arm, and says so per frame.
  {
    constexpr int kSize = 64, kC = 6;
    const int n = detect::NumAnchors(kSize);
    std::vector<float> v(static_cast<std::size_t>(kC * n), 0.0f);
    for (int row = 0; row < kC; ++row)
      v[static_cast<std::size_t>(row * n + 5)] = std::array<float, kC>{8, 20, 6, 6, 0.9f, 0}[row];
    std::ofstream(*dir_ / "hand.onnx", std::ios::binary)
        << testing::ConstantOutputModel(kSize, kC, v, "{0: 'hand'}");
  }
  r = Run(fmt::format(
      "imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml --hand {1}/hand.onnx "
      "--fixtures grayBox,blueBox --out {1}/model",
      Demo(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("the hand model and the foreground disagree in"));
  {
    const auto rates = nlohmann::json::parse(ReadFile(*dir_ / "model" / "detection_rates.json"));
    EXPECT_EQ(rates["hand_source"], "model");
    EXPECT_GT(rates["hand_agreement"]["frames_disagreeing"].get<int>(), 300);
    const std::string csv = ReadFile(*dir_ / "model" / "hand_agreement.csv");
    EXPECT_THAT(csv,
                HasSubstr("frame,model_u,model_v,foreground_u,foreground_v,distance_px,agree"));
  }
  // The detections as the models gave them, one file a frame, run again from them (the hand
  // model's own class in them is dropped when a hand model is given): the same segmentation.
  EXPECT_THAT(ReadFile(*dir_ / "model" / "detections" / "000010.txt"), HasSubstr("0 0."));
  EXPECT_THAT(ReadFile(*dir_ / "model" / "detections" / "data.yaml"), HasSubstr("  0: hand\n"));
  r = Run(
      fmt::format("imitate {0} --detections {1}/model/detections --data "
                  "{1}/model/detections/data.yaml --hand {1}/hand.onnx --fixtures grayBox,blueBox "
                  "--out "
                  "{1}/model_again",
                  Demo(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  {
    const auto a = nlohmann::json::parse(ReadFile(*dir_ / "model" / "segmentation.json"));
    const auto b = nlohmann::json::parse(ReadFile(*dir_ / "model_again" / "segmentation.json"));
    EXPECT_EQ(a["order"], b["order"]);
    EXPECT_EQ(a["sequence"], b["sequence"]);
  }
  r =
      Run(fmt::format("plan --task {}/task.json --start 0.1,0.2,0.5 --objects "
                      "'star=0.05,0.0,0.8;cuboid=0.2,0.0,0.8' "
                      "--out {}/plan",
                      Imitated(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("for 4 action(s)"));
  EXPECT_THAT(ReadFile(*dir_ / "plan" / "program.script"), HasSubstr("def cad2skill_task():"));
  EXPECT_THAT(ReadFile(*dir_ / "plan" / "waypoints.csv"), HasSubstr("closed,grasp,star"));
  EXPECT_THAT(r.err, HasSubstr("lands on it"));
  // One name twice, and a workspace the plan leaves, are refused.
  r =
      Run(fmt::format("plan --task {}/task.json --start 0.1,0.2,0.5 --objects "
                      "'star=0.05,0.0,0.8;star=0.2,0.0,0.8' --out {}/plan2",
                      Imitated(), dir_->string()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("'star' is given twice"));
  r = Run(fmt::format("plan --task {}/task.json --start 0.1,0.2,0.5 --max-reach 0.3 --out {}/plan3",
                      Imitated(), dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("is outside the workspace"));
  // The steps alone, on the trajectories imitate wrote.
  const std::string t = Imitated() + "/trajectories/";
  r = Run(fmt::format(
      "segment --hand {0}hand.csv --object star={0}star.csv --object octagon={0}octagon.csv "
      "--out {1}/seg",
      t, dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("release  octagon"));
  EXPECT_THAT(ReadFile(*dir_ / "seg" / "segmentation.json"), HasSubstr("\"skill\": \"move\""));
  // On raw trajectories with the missed frames as nan (imitate's positions before smoothing,
  // the carried, backfilled and refused rows blanked), segment fills and smooths as imitate does
  // and gives imitate's segmentation, frame for frame. Its own refusal of one-off jumps is off
  // here: imitate's was made with the refused samples in the windows, and without them the medians
  // move (the rule is not idempotent).
  {
    const auto imitated = nlohmann::json::parse(ReadFile(Imitated() + "/segmentation.json"));
    std::string objects;
    for (const std::string name : {"hand", "cuboid", "star", "parallelogram", "octagon"}) {
      std::istringstream in(ReadFile(t + name + ".csv"));
      std::string line, raw = "time_s,x,y,z\n";
      std::getline(in, line);
      while (std::getline(in, line)) {
        std::vector<std::string> c;
        std::stringstream ls(line);
        for (std::string cell; std::getline(ls, cell, ',');) c.push_back(cell);
        const bool missed =
            c[11] == "carried_forward" || c[11] == "backfilled" || c[11] == "outlier";
        raw += c[1] + "," + (missed ? "nan,nan,nan" : c[5] + "," + c[6] + "," + c[7]) + "\n";
      }
      WriteFileAtomic(*dir_ / ("raw_" + name + ".csv"), raw);
      if (name != "hand")
        objects += fmt::format(" --object {0}={1}/raw_{0}.csv", name, dir_->string());
    }
    r = Run(fmt::format(
        "segment --hand {0}/raw_hand.csv{1} --set imitate.outliers.radius_m=0 --out {0}/seg_raw",
        dir_->string(), objects));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.err, HasSubstr("without a position, filled and smoothed"));
    const auto raw = nlohmann::json::parse(ReadFile(*dir_ / "seg_raw" / "segmentation.json"));
    for (const char* key : {"order", "objects", "sequence"})
      EXPECT_EQ(raw[key], imitated[key]) << key;
    // imitate's own CSVs give it too (their raw_ columns and fill flags).
    std::string own;
    for (const std::string name : {"cuboid", "star", "parallelogram", "octagon"})
      own += fmt::format(" --object {0}={1}{0}.csv", name, t);
    r = Run(fmt::format("segment --hand {0}hand.csv{1} --out {2}/seg_own", t, own, dir_->string()));
    ASSERT_EQ(r.code, 0) << r.err;
    const auto mine = nlohmann::json::parse(ReadFile(*dir_ / "seg_own" / "segmentation.json"));
    EXPECT_EQ(mine["sequence"], imitated["sequence"]);
    // --set without --config overrides the defaults: the hand's stops off, no frame comes from
    // them; a key that does not exist is named.
    r =
        Run(fmt::format("segment --hand {0}hand.csv{1} --set imitate.hand_stops.enabled=false "
                        "--out {2}/seg_nostops",
                        t, own, dir_->string()));
    ASSERT_EQ(r.code, 0) << r.err;
    const auto nostops =
        nlohmann::json::parse(ReadFile(*dir_ / "seg_nostops" / "segmentation.json"));
    for (const auto& [name, o] : nostops["objects"].items()) {
      EXPECT_NE(o["release_source"], "hand_stop") << name;
      EXPECT_NE(o["grasp_source"], "hand_stop") << name;
    }
    r = Run(
        fmt::format("segment --hand {0}hand.csv{1} --set imitate.hand_stops.radius=0.01", t, own));
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("radius"));
    // Without smoothing, a missed frame is an error naming the file and line.
    r = Run(fmt::format("segment --no-smooth --hand {0}/raw_hand.csv{1}", dir_->string(), objects));
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("raw_hand.csv:2: no position"));
    r =
        Run(fmt::format("segment --hand {0}/raw_hand.csv --object star={0}/raw_star.csv "
                        "--object star={0}/raw_star.csv",
                        dir_->string()));
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("'star' is given twice"));
  }
  r = Run(
      fmt::format("dmp fit --csv {0}hand.csv --from 100 --to 200 --ridge 0.1 --out {1}/reach.json",
                  t, dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("101 samples, 20 basis, lambda 0.1"));
  r =
      Run(fmt::format("dmp rollout --dmp {0}/reach.json --start 0,0,0.8 --goal 0.1,0.05,0.7 --dt "
                      "0.01 --out {0}/r.csv",
                      dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(ReadFile(*dir_ / "r.csv"), HasSubstr("frame,time_s,x,y,z"));
}

TEST_F(ImitateCli, BadInputIsNamed) {
  Simulate("--size 96x54 --set 'task.pieces=[star]'");
  auto r = Run(
      fmt::format("imitate {0} --detections {0}/truth/labels --names a,b,c --hand none --out {1}/x",
                  Demo(), dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("--hand none takes the hand from the objects' class 'hand', but "
                               "--names/--data has no such class (classes: a, b, c)"));
  r = Run(fmt::format("imitate {0} --detections {0}/truth/labels --names a,b,c --out {1}/x", Demo(),
                      dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("000000.txt:3: class 4 is not one of the 3 names"));
  r = Run(fmt::format("imitate {0} --out {1}/y", Demo(), dir_->string()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("give --objects (an ONNX model) or --detections"));
  r =
      Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml "
                      "--pieces sphere --out {1}/z",
                      Demo(), dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("'sphere' is not a class"));
  // A truth file that is not there is named before the run, and nothing is written.
  r =
      Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml "
                      "--truth {1}/none.json --out {1}/t",
                      Demo(), dir_->string()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("none.json"));
  EXPECT_FALSE(fs::exists(*dir_ / "t"));
  r =
      Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml "
                      "--depth-model {1}/glpn.onnx --out {1}/m",
                      Demo(), dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("glpn.onnx"));
  r = Run(fmt::format("imitate {0}/take.bag --detections {1}/truth/labels --out {0}/b",
                      dir_->string(), Demo()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("take.bag"));
  // A depth model (a 1x1 convolution of the red channel: the number does not matter here) is
  // run on the frames where a detection has no valid depth, and those are flagged.
  {
    detect::OnnxGraphBuilder b;
    b.Input("images", {1, 3, 54, 96});
    const std::string w = b.Initializer("w", {1, 3, 1, 1}, {0.1f, 0.0f, 0.0f});
    const std::string bias = b.Initializer("b", {1}, {1.0f});
    b.Node("Conv", {"images", w, bias}, {{"kernel_shape", std::vector<std::int64_t>{1, 1}}},
           {"depth"});
    b.Output("depth", {1, 1, 54, 96});
    WriteFileAtomic(*dir_ / "mono.onnx", b.Serialize());
  }
  r =
      Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {0}/truth/data.yaml "
                      "--depth-model {1}/mono.onnx --out {1}/m",
                      Demo(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(ReadFile(*dir_ / "m" / "trajectories" / "hand.csv"), HasSubstr(",depth_model\n"));
  // A class named to climb out of --out writes its files under it, under a plain name; two names
  // that would share a file are refused.
  {
    std::string yaml = ReadFile(Demo() + "/truth/data.yaml");
    const auto at = yaml.find(": star\n");
    ASSERT_NE(at, std::string::npos) << yaml;
    std::string evil = yaml, twins = yaml;
    evil.replace(at, 7, ": \"../../evil\"\n");
    twins.replace(at, 7, ": \"a/b\"\n");
    twins.replace(twins.find(": blueBox\n"), 10, ": a_b\n");
    WriteFileAtomic(*dir_ / "evil.yaml", evil);
    WriteFileAtomic(*dir_ / "twins.yaml", twins);
  }
  r = Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {1}/evil.yaml --out {1}/e",
                      Demo(), dir_->string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(*dir_ / "e" / "trajectories" / "_.._.._evil.csv"));
  EXPECT_TRUE(fs::exists(*dir_ / "e" / "plots" / "segmentation__.._.._evil.png"));
  EXPECT_FALSE(fs::exists(*dir_ / "evil.csv"));
  EXPECT_FALSE(fs::exists(dir_->parent_path() / "evil.csv"));
  EXPECT_THAT(ReadFile(*dir_ / "e" / "segmentation.json"), HasSubstr("\"../../evil\""));
  r = Run(fmt::format("imitate {0} --detections {0}/truth/labels --data {1}/twins.yaml --out {1}/t",
                      Demo(), dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("'a_b' and 'a/b' would share the file name 'a_b'"));
  r = Run(fmt::format("plan --task {0}/demo/demo.json --start 0.1,0.2,0.3 --out {0}/p",
                      dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("not a cad2skill task model"));
  WriteFileAtomic(*dir_ / "bad.csv", "time_s,x,y\n0,1,2\n");
  r = Run(fmt::format("dmp fit --csv {0}/bad.csv --out {0}/d.json", dir_->string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:1: no 'z' column"));
}

}  // namespace
}  // namespace cad2skill
