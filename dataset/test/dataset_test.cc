// The dataset module's own steps, without the binary: shards, the project config and its hash,
// the drop stage's resume and its independence of the thread count, file names.
#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/config.h"
#include "core/error.h"
#include "core/io.h"
#include "dataset/drop_scenes.h"
#include "dataset/generate.h"
#include "dataset/project_config.h"
#include "dataset/render_scenes.h"
#include "tests/support/test_dir.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Two of the paper's objects, a short drop.
std::string SmallConfig(const std::string& comment = "", double max_time_s = 2.0) {
  return fmt::format(R"(seed: 7
{}
objects:
  - name: cuboid
    mesh: {}/assets/objects/cuboid.obj
    unit: mm
    instances: 2
  - name: star
    mesh: {}/assets/objects/star.obj
    unit: mm
    instances: 1
drop:
  max_time_s: {}
)",
                     comment, CAD2SKILL_SOURCE_DIR, CAD2SKILL_SOURCE_DIR, max_time_s);
}

class DatasetDir : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_dataset"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST(Shards, FromFlagsAndSchedulers) {
  const auto env = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  const auto none = env({});
  EXPECT_EQ(dataset::ResolveShard("", 0, none).count, 1);
  const auto s = dataset::ResolveShard("2/5", 0, none);
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 5);
  const auto slurm = dataset::ResolveShard("", 0,
                                           env({{"SLURM_ARRAY_TASK_ID", "4"},
                                                {"SLURM_ARRAY_TASK_COUNT", "4"},
                                                {"SLURM_ARRAY_TASK_MIN", "1"}}));
  EXPECT_EQ(slurm.index, 3);
  EXPECT_EQ(slurm.count, 4);
  const auto k8s = dataset::ResolveShard("", 6, env({{"JOB_COMPLETION_INDEX", "5"}}));
  EXPECT_EQ(k8s.index, 5);
  EXPECT_EQ(k8s.count, 6);
  EXPECT_THROW(dataset::ResolveShard("", 0, env({{"JOB_COMPLETION_INDEX", "5"}})), UsageError);
  const auto aws = dataset::ResolveShard(
      "", 0, env({{"AWS_BATCH_JOB_ARRAY_INDEX", "0"}, {"AWS_BATCH_JOB_ARRAY_SIZE", "10"}}));
  EXPECT_EQ(aws.count, 10);
  EXPECT_THROW(dataset::ResolveShard("1-3", 0, none), UsageError);
  EXPECT_THROW(dataset::ResolveShard(
                   "", 0, env({{"SLURM_ARRAY_TASK_ID", "x"}, {"SLURM_ARRAY_TASK_COUNT", "2"}})),
               UsageError);
}

TEST(ProjectConfig, TheHashFollowsTheValuesNotTheCommentsOrTheLayout) {
  const auto a = dataset::LoadProjectConfigString(SmallConfig(), "a.yaml");
  const auto b = dataset::LoadProjectConfigString(SmallConfig("# a comment\n\n"), "b.yaml");
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.resolved_yaml, b.resolved_yaml);
  const auto c = dataset::LoadProjectConfigString(SmallConfig("", 2.5), "c.yaml");
  EXPECT_NE(a.hash, c.hash);
  const auto d = dataset::LoadProjectConfigString(SmallConfig(), "d.yaml", {"seed=8"});
  EXPECT_NE(a.hash, d.hash);
  EXPECT_EQ(d.seed, 8u);
}

TEST(ProjectConfig, ABadValueIsNamedWithItsKey) {
  try {
    dataset::LoadProjectConfigString(SmallConfig("", -1.0), "bad.yaml");
    FAIL() << "a negative drop time was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.yaml"));
    EXPECT_THAT(e.what(), HasSubstr("max_time_s"));
  }
  try {
    dataset::LoadProjectConfigString(SmallConfig("unknown_section: 1"), "bad.yaml");
    FAIL() << "an unknown key was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown_section"));
  }
}

TEST(FileNames, ScenesAreNumberedWithZeros) {
  EXPECT_EQ(dataset::SceneFileName(7), "scene_0007.json");
  EXPECT_EQ(dataset::SceneFolderName(12), "000012");
}

TEST_F(DatasetDir, DropResumesFinishedScenesAndRedoesOnesOfAnotherConfig) {
  const auto config = dataset::LoadProjectConfigString(SmallConfig(), "small.yaml");
  dataset::DropRunOptions o;
  o.scenes = 3;
  o.out = dir_ / "one_thread";
  const auto first = dataset::RunDrop(config, o);
  EXPECT_EQ(first.written, 3);
  EXPECT_EQ(first.skipped, 0);
  const std::string scene1 = ReadFile(o.out / dataset::SceneFileName(1));

  // Again: nothing to do.
  const auto again = dataset::RunDrop(config, o);
  EXPECT_EQ(again.written, 0);
  EXPECT_EQ(again.skipped, 3);

  // A scene cut short (an interrupted write) and one of another config are made again, the
  // same bytes as before.
  WriteFileAtomic(o.out / dataset::SceneFileName(1), "{\"index\": 1");
  const auto other = dataset::LoadProjectConfigString(SmallConfig("", 2.5), "small.yaml");
  dataset::DropRunOptions o2 = o;
  o2.scenes = 1;
  o2.first_scene = 2;
  dataset::RunDrop(other, o2);
  const auto resumed = dataset::RunDrop(config, o);
  EXPECT_EQ(resumed.written, 2);
  EXPECT_EQ(resumed.skipped, 1);
  EXPECT_EQ(ReadFile(o.out / dataset::SceneFileName(1)), scene1);

  // Two threads: the same files.
  dataset::DropRunOptions two = o;
  two.jobs = 2;
  two.out = dir_ / "two_threads";
  dataset::RunDrop(config, two);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(ReadFile(two.out / dataset::SceneFileName(i)),
              ReadFile(o.out / dataset::SceneFileName(i)))
        << "scene " << i;
  }
}

TEST_F(DatasetDir, DropRefusesNegativeCounts) {
  const auto config = dataset::LoadProjectConfigString(SmallConfig(), "small.yaml");
  dataset::DropRunOptions o;
  o.scenes = -1;
  o.out = dir_;
  EXPECT_THROW(dataset::RunDrop(config, o), UsageError);
}

}  // namespace
}  // namespace cad2skill
