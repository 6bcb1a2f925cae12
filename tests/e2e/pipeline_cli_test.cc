// End-to-end: `cad2skill pipeline` with the quick config at test size (5 scenes of 64 x 48, two
// training batches of the tiny model, a 96 x 54 demonstration imitated from its truth labels,
// since a detector trained for two batches finds nothing): generation split over two shards,
// then every stage runs and writes its folder; a re-run skips them all; a changed plan setting with
// --from plan reruns the plan only; the report opens in headless Chromium with every image decoded
// and its tables present.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/io.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_dir.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class PipelineCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_e2e_pipeline"); }
  void TearDown() override { fs::remove_all(dir_); }
  testing::CliResult Run(const std::string& args) { return testing::RunCli(dir_, args); }
  static std::string Config() {
    return std::string(CAD2SKILL_SOURCE_DIR) + "/configs/pipeline_quick.yaml";
  }
  static std::string TestSize() {
    std::string s;
    for (const char* kv :
         {"generate.scenes=5", "generate.views=1", "generate.width=64", "generate.height=48",
          "train.epochs=1", "train.imgsz=64", "train.model=t", "train.batch=2",
          "train.max_batches=2", "demo.width=96", "demo.height=54", "imitate.detections=truth",
          "hand=true", "hand_instances=2", "imitate.hand=none",
          "objects_set=[drop.min_time_s=0.5,drop.max_time_s=1]"})
      s += fmt::format(" --set 'pipeline.{}'", kv);
    return s;
  }
  fs::path dir_;
};

std::string Capture(const std::string& command) {
  std::string out;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return out;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), static_cast<int>(buf.size()), pipe.get())) out += buf.data();
  return out;
}

std::string Chromium() {
  if (const char* env = std::getenv("CHROMIUM")) return env;
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    const std::string path = Capture(fmt::format("command -v {} 2>/dev/null", name));
    if (!path.empty()) return path.substr(0, path.find('\n'));
  }
  return "";
}

std::map<std::string, std::string> Stages(const fs::path& run) {
  std::map<std::string, std::string> status;
  for (const auto& s : nlohmann::json::parse(ReadFile(run / "stages.json")))
    status[s["stage"].get<std::string>()] = s["status"].get<std::string>();
  return status;
}

TEST_F(PipelineCli, QuickPipelineAtTestSizeEndToEndThenSkippedThenPartly) {
  const fs::path run = dir_ / "run";
  // Generation as two cluster shards first: each makes its scenes only, nothing is finalized.
  for (const char* shard : {"0/2", "1/2"}) {
    const auto s = Run(fmt::format("pipeline --config {} --out {}{} --shard {}", Config(),
                                   run.string(), TestSize(), shard));
    ASSERT_EQ(s.code, 0) << s.err;
    EXPECT_FALSE(fs::exists(run / "dataset" / "data.yaml")) << shard;
    EXPECT_FALSE(fs::exists(run / "dataset" / "stage.json")) << shard;
  }
  EXPECT_EQ(
      std::distance(fs::directory_iterator(run / "dataset" / "meta"), fs::directory_iterator{}), 5);
  // Then the whole pipeline: generation finds the scenes done and finalizes, the rest runs.
  auto r = Run(fmt::format("pipeline --config {} --out {}{}", Config(), run.string(), TestSize()));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const auto& [stage, status] : Stages(run)) EXPECT_EQ(status, "ran") << stage;
  for (const char* file :
       {"dataset/data.yaml", "dataset/cad/hand.obj", "train/best.onnx", "train/results.csv",
        "validate/metrics.json", "validate/PR_curve.png", "demo/recording/intrinsics.json",
        "imitate/task.json", "imitate/detection_rates.json", "imitate/evaluation.json",
        "plan/waypoints.csv", "plan/program.script", "report/index.html", "report/summary.md"})
    EXPECT_TRUE(fs::exists(run / file)) << file;
  EXPECT_THAT(ReadFile(run / "dataset" / "data.yaml"), HasSubstr("  6: hand\n"));
  // With the hand as a class: its skin drawn per instance as the demonstration draws it, and the
  // sleeved forearm, unlabelled, beside it; no hand distractor.
  const std::string scene = ReadFile(run / "dataset" / "scenes" / "scene_0000.json");
  EXPECT_THAT(scene, HasSubstr("\"class\": \"sleeve_distractor\""));
  EXPECT_THAT(scene, ::testing::Not(HasSubstr("hand_distractor")));
  EXPECT_THAT(ReadFile(run / "dataset" / "config.resolved.yaml"),
              HasSubstr("per scene, skin from 0.800 0.560 0.450 to 0.100 0.050 0.030)"));
  const std::string md = ReadFile(run / "report" / "summary.md");
  EXPECT_THAT(md, HasSubstr("| class | images | instances | P | R | mAP50 | mAP50-95 |"));
  EXPECT_THAT(md, HasSubstr("| class | < 8 px | 8-16 px | 16-32 px | 32-64 px | >= 64 px |"));
  EXPECT_THAT(md, HasSubstr("Task order found: cuboid, star, parallelogram, octagon."));
  EXPECT_THAT(md, HasSubstr("| generate | ran |"));
  EXPECT_THAT(ReadFile(run / "plan" / "waypoints.csv"), HasSubstr("closed,grasp,cuboid"));

  // Unchanged: every stage skipped.
  r = Run(fmt::format("pipeline --config {} --out {}{}", Config(), run.string(), TestSize()));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const auto& [stage, status] : Stages(run))
    if (stage != "report") {
      EXPECT_EQ(status, "skipped") << stage;
    }
  // A new plan setting, from the plan on: only the plan runs.
  // The second time nothing changed (e.g. a new build): --from still re-runs its stage, not the
  // earlier ones.
  const std::string before = ReadFile(run / "plan" / "waypoints.csv");
  for (int pass = 0; pass < 2; ++pass) {
    r = Run(fmt::format(
        "pipeline --config {} --out {}{} --set pipeline.plan.shift=[0.1,0,0] --from plan", Config(),
        run.string(), TestSize()));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(Stages(run)["plan"], "ran") << pass;
    EXPECT_EQ(Stages(run)["imitate"], "skipped") << pass;
    if (pass == 0) {
      EXPECT_NE(ReadFile(run / "plan" / "waypoints.csv"), before);
    }
  }

  // The page in a real browser: every image decodes, the tables are there.
  const std::string chromium = Chromium();
  ASSERT_FALSE(chromium.empty())
      << "headless Chromium is needed for the report test (Debian package chromium; "
         "scripts/install-deps.sh installs it)";
  const std::string dom = Capture(fmt::format(
      "'{}' --headless --no-sandbox --disable-gpu --disable-dev-shm-usage "
      "--user-data-dir='{}' --virtual-time-budget=10000 --dump-dom 'file://{}' 2>/dev/null",
      chromium, (dir_ / "chromium-profile").string(),
      fs::absolute(run / "report" / "index.html").string()));
  const auto images = dom.find("data-images=\"");
  ASSERT_NE(images, std::string::npos) << "the page's load handler did not run:\n"
                                       << dom.substr(0, 2000);
  const int n = std::atoi(dom.c_str() + images + 13);
  const auto loaded = dom.find("data-images-loaded=\"");
  ASSERT_NE(loaded, std::string::npos);
  EXPECT_GE(n, 15) << "samples, curves, PR curve, confusion matrix, trajectory/segmentation/DMP";
  EXPECT_EQ(std::atoi(dom.c_str() + loaded + 20), n) << "images that did not load";
  const auto tables = dom.find("data-tables=\"");
  ASSERT_NE(tables, std::string::npos);
  EXPECT_GE(std::atoi(dom.c_str() + tables + 13), 8);
  EXPECT_THAT(dom, HasSubstr("<th>mAP50-95</th>"));
  EXPECT_THAT(dom, HasSubstr("Task order found: cuboid, star, parallelogram, octagon."));
}

// Without the hand class the dataset has the proxy hand and its sleeve as distractors: in the
// scenes and the BOP ground truth, not in `names` or the labels.
TEST_F(PipelineCli, WithoutTheHandClassTheHandIsADistractor) {
  const fs::path run = dir_ / "run";
  const auto r = Run(fmt::format(
      "pipeline --config {} --out {}{} --set pipeline.hand=false --set pipeline.imitate.hand=auto "
      "--until generate",
      Config(), run.string(), TestSize()));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string data = ReadFile(run / "dataset" / "data.yaml");
  EXPECT_THAT(data, HasSubstr("  5: octagon\n"));
  EXPECT_THAT(data, ::testing::Not(HasSubstr("hand")));
  EXPECT_THAT(data, ::testing::Not(HasSubstr("  6:")));
  EXPECT_TRUE(fs::is_regular_file(run / "dataset" / "cad" / "hand_distractor.obj"));
  EXPECT_TRUE(fs::is_regular_file(run / "dataset" / "cad" / "sleeve_distractor.obj"));
  const std::string scene = ReadFile(run / "dataset" / "scenes" / "scene_0000.json");
  EXPECT_THAT(scene, HasSubstr("\"class\": \"hand_distractor\""));
  EXPECT_THAT(scene, HasSubstr("\"class\": \"sleeve_distractor\""));
  for (const auto& e : fs::recursive_directory_iterator(run / "dataset" / "labels")) {
    if (!e.is_regular_file()) continue;
    std::istringstream in(ReadFile(e.path()));
    for (std::string line; std::getline(in, line);)
      EXPECT_LT(std::stoi(line.substr(0, line.find(' '))), 6) << e.path() << ": " << line;
  }
}

// The generate stage is keyed by the resolved settings and the mesh files' content: a changed
// comment in the objects' YAML keeps the dataset, a changed mesh file makes it afresh.
TEST_F(PipelineCli, AChangedMeshFileRerunsGenerateAndAChangedCommentDoesNot) {
  const fs::path src = CAD2SKILL_SOURCE_DIR;
  fs::create_directories(dir_ / "configs");
  fs::create_directories(dir_ / "assets");
  fs::copy(src / "assets" / "objects", dir_ / "assets" / "objects", fs::copy_options::recursive);
  for (const char* f : {"pipeline_quick.yaml", "paper.yaml", "demo_paper.yaml"})
    fs::copy_file(src / "configs" / f, dir_ / "configs" / f);
  const std::string config = (dir_ / "configs" / "pipeline_quick.yaml").string();
  const fs::path run = dir_ / "run";
  const std::string cmd = fmt::format("pipeline --config {} --out {}{} --until generate", config,
                                      run.string(), TestSize());
  auto r = Run(cmd);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Stages(run)["generate"], "ran");
  const auto labels = [&] {  // every label file of the dataset, in name order
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(run / "dataset" / "labels"))
      if (e.is_regular_file()) files[e.path().string()] = ReadFile(e.path());
    std::string all;
    for (const auto& [name, text] : files) all += name + "\n" + text;
    return all;
  };
  const std::string before = labels();
  ASSERT_FALSE(before.empty());

  WriteFileAtomic(dir_ / "configs" / "paper.yaml",
                  "# a comment only\n" + ReadFile(dir_ / "configs" / "paper.yaml"));
  r = Run(cmd);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Stages(run)["generate"], "skipped");

  // The cuboid twice as large (the same file name): the stage runs, from an empty folder.
  const fs::path cuboid = dir_ / "assets" / "objects" / "cuboid.obj";
  std::string obj;
  for (const auto& line : [&] {
         std::vector<std::string> lines;
         std::istringstream in(ReadFile(cuboid));
         for (std::string l; std::getline(in, l);) lines.push_back(l);
         return lines;
       }()) {
    double x, y, z;
    if (std::sscanf(line.c_str(), "v %lf %lf %lf", &x, &y, &z) == 3)
      obj += fmt::format("v {} {} {}\n", 2 * x, 2 * y, 2 * z);
    else
      obj += line + "\n";
  }
  WriteFileAtomic(cuboid, obj);
  r = Run(cmd);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Stages(run)["generate"], "ran");
  EXPECT_THAT(r.out + r.err, HasSubstr("pipeline: generate: the inputs changed: made afresh"));
  EXPECT_NE(labels(), before);
}

TEST_F(PipelineCli, BadConfigAndMissingStagesAreNamed) {
  auto r = Run(fmt::format("pipeline --config {} --out {}/run --set pipeline.train.imgsz=100",
                           Config(), dir_.string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("pipeline.train.imgsz"));
  EXPECT_THAT(r.err, HasSubstr("multiple of 32"));
  r = Run(fmt::format("pipeline --config {} --out {}/run --from imitate", Config(), dir_.string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("stage 'generate' has not run"));
  r = Run(fmt::format("pipeline --config {} --out {}/run --from mapping", Config(), dir_.string()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("mapping"));
  WriteFileAtomic(dir_ / "p.yaml",
                  "pipeline:\n  objects: nowhere.yaml\n  demo: {config: x.yaml}\n");
  r = Run(fmt::format("pipeline --config {}/p.yaml --out {}/run2", dir_.string(), dir_.string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("nowhere.yaml"));
}

}  // namespace
}  // namespace cad2skill
