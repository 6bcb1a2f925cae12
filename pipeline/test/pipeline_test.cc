// The pipeline's own pieces, without running a stage: stage keys (shard resolution:
// tests/e2e/generate_cli_test.cc, Shards.FromFlagsAndSchedulers).
#include "pipeline/pipeline.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill::pipeline {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(StageKey, SettingsUpstreamKeysAndFileContentEachChangeIt) {
  const fs::path dir =
      fs::temp_directory_path() / ("cad2skill_stage_key_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path mesh = dir / "part.obj";
  WriteFileAtomic(mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string key = StageKey("generate", {"settings", "upstream"}, {mesh});
  EXPECT_EQ(key, StageKey("generate", {"settings", "upstream"}, {mesh}));  // deterministic
  EXPECT_NE(key, StageKey("train", {"settings", "upstream"}, {mesh}));
  EXPECT_NE(key, StageKey("generate", {"settings 2", "upstream"}, {mesh}));
  EXPECT_NE(key, StageKey("generate", {"settings", "upstream 2"}, {mesh}));
  // The parts are separated: moving text from one part to the next is another key.
  EXPECT_NE(StageKey("s", {"ab", "c"}, {}), StageKey("s", {"a", "bc"}, {}));
  // The file's content counts, not its time.
  const auto time = fs::last_write_time(mesh);
  fs::last_write_time(mesh, time + std::chrono::hours(1));
  EXPECT_EQ(key, StageKey("generate", {"settings", "upstream"}, {mesh}));
  WriteFileAtomic(mesh, "v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_NE(key, StageKey("generate", {"settings", "upstream"}, {mesh}));
  try {
    StageKey("generate", {}, {dir / "gone.obj"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("pipeline: generate: input file"));
    EXPECT_THAT(e.what(), HasSubstr("gone.obj is missing"));
  }
  fs::remove_all(dir);
}

// The one rule of every stage: run when new or changed, skipped when done with the same key,
// forced by --from, refused before --from when not done; a resumable stage keeps its folder
// only for a run with its own key.
TEST(StageRunner, RunsSkipsResumesAndForces) {
  const fs::path dir =
      fs::temp_directory_path() / ("cad2skill_stage_runner_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  int runs = 0;
  Stage s{"train", dir / "train", "key1", /*resumable=*/false, [&] {
            ++runs;
            WriteFileAtomic(dir / "train" / "out.txt", std::to_string(runs));
          }};
  const StageRange all{0, 5, ""};
  EXPECT_FALSE(StageDone(s));
  EXPECT_EQ(RunOrSkip(s, 1, all).status, "ran");
  EXPECT_TRUE(StageDone(s));
  EXPECT_EQ(StartedKey(s), "key1");
  EXPECT_EQ(RunOrSkip(s, 1, all).status, "skipped");
  EXPECT_EQ(runs, 1);
  // --from this stage (or an earlier one) runs it again.
  EXPECT_EQ(RunOrSkip(s, 1, StageRange{1, 5, "train"}).status, "ran");
  EXPECT_EQ(runs, 2);
  // Before --from: left alone when done; outside --until: not run.
  EXPECT_EQ(RunOrSkip(s, 1, StageRange{2, 5, "validate"}).status, "skipped");
  EXPECT_EQ(RunOrSkip(s, 1, StageRange{0, 0, ""}).status, "not run");
  EXPECT_EQ(runs, 2);

  // A new key: a stage that cannot resume starts from an empty folder.
  WriteFileAtomic(s.dir / "left_over.txt", "x");
  s.key = "key2";
  EXPECT_FALSE(StageDone(s));
  try {
    RunOrSkip(s, 1, StageRange{2, 5, "validate"});
    FAIL() << "a stage before --from that is not done with its key was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("--from validate: stage 'train' has not run"));
  }
  EXPECT_EQ(RunOrSkip(s, 1, all).status, "ran");
  EXPECT_FALSE(fs::exists(s.dir / "left_over.txt"));

  // A resumable stage interrupted with its key keeps its folder; with another key it does not.
  Stage r{"generate", dir / "generate", "g1", /*resumable=*/true, [&] {
            ++runs;
            WriteFileAtomic(dir / "generate" / "scene_1.json", "{}");
            throw Error("interrupted");
          }};
  EXPECT_THROW(RunOrSkip(r, 0, all), Error);
  EXPECT_EQ(StartedKey(r), "g1");
  EXPECT_FALSE(StageDone(r));
  r.run = [&] { EXPECT_TRUE(fs::exists(dir / "generate" / "scene_1.json")); };
  EXPECT_EQ(RunOrSkip(r, 0, all).status, "ran");
  r.key = "g2";
  r.run = [&] { EXPECT_FALSE(fs::exists(dir / "generate" / "scene_1.json")); };
  EXPECT_EQ(RunOrSkip(r, 0, all).status, "ran");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cad2skill::pipeline

namespace cad2skill::pipeline {
namespace {

// Without a hand class the proxy hand and its sleeve are distractors by default (one of each);
// with the hand class none, and asking for both is an error naming the key.
TEST(PipelineConfig, HandDistractorsFollowTheHandClass) {
  const std::string quick = std::string(CAD2SKILL_SOURCE_DIR) + "/configs/pipeline_quick.yaml";
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.hand=false"}).hand_distractors, 1);
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.hand=false", "pipeline.hand_distractors=0"})
                .hand_distractors,
            0);
  EXPECT_EQ(LoadPipelineConfig(quick, {}).hand_distractors, 0);  // the preset has the hand class
  // The sleeve: one with the hand class, as many as the hands without it, or as asked.
  EXPECT_EQ(LoadPipelineConfig(quick, {}).sleeve_distractors, 1);
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.hand=false", "pipeline.hand_distractors=3"})
                .sleeve_distractors,
            3);
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.sleeve_distractors=0"}).sleeve_distractors, 0);
  try {
    LoadPipelineConfig(quick, {"pipeline.sleeve_distractors=-1"});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("pipeline.sleeve_distractors"));
  }
  try {
    LoadPipelineConfig(quick, {"pipeline.hand=true", "pipeline.hand_distractors=1"});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("pipeline.hand_distractors: the hand is a class"));
  }
}

TEST(PipelineConfig, UltralyticsLossTermsReachTheTrainStage) {
  const std::string quick = std::string(CAD2SKILL_SOURCE_DIR) + "/configs/pipeline_quick.yaml";
  const PipelineConfig plain =
      LoadPipelineConfig(quick, {"pipeline.train.enlarge_small_boxes=false"});
  EXPECT_EQ(plain.train.angle_gain, 0);
  EXPECT_FALSE(plain.train.enlarge_small_boxes);
  const PipelineConfig c = LoadPipelineConfig(
      quick, {"pipeline.train.angle_gain=1.5", "pipeline.train.enlarge_small_boxes=true"});
  EXPECT_EQ(c.train.angle_gain, 1.5);
  EXPECT_TRUE(c.train.enlarge_small_boxes);
  try {
    LoadPipelineConfig(quick, {"pipeline.train.angle_gain=-1"});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("pipeline.train.angle_gain"));
  }
}

TEST(PipelineConfig, ValPeriodAndNominalBatchReachTheTrainStage) {
  const std::string quick = std::string(CAD2SKILL_SOURCE_DIR) + "/configs/pipeline_quick.yaml";
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.train.val_period=3"}).train.val_period, 3);
  EXPECT_EQ(LoadPipelineConfig(quick, {"pipeline.train.nbs=16"}).train.nbs, 16);
  for (const std::string bad : {"pipeline.train.val_period=0", "pipeline.train.nbs=0"}) {
    try {
      LoadPipelineConfig(quick, {bad});
      FAIL() << "no error for " << bad;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(bad.substr(0, bad.find('='))));
    }
  }
}

}  // namespace
}  // namespace cad2skill::pipeline
