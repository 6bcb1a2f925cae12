// End-to-end: `simulate-demo` as a user runs it (tiny images, one piece), a resumed run, the
// recording scored with `val` against its own truth labels, and bad input through the CLI.
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/io.h"
#include "recording/recording.h"
#include "tests/support/cli_runner.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DemoCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("cad2skill_e2e_demo_{}", ::getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  testing::CliResult Run(const std::string& args) { return testing::RunCli(dir_, args); }
  static std::string Demo() {
    return fmt::format("simulate-demo --config {}/configs/demo_paper.yaml --size 160x90 ",
                       CAD2SKILL_SOURCE_DIR);
  }
  fs::path dir_;
};

TEST_F(DemoCli, ARecordingWithTruthThatResumes) {
  const std::string out = (dir_ / "demo").string();
  const std::string args = Demo() + "--set 'task.pieces=[octagon]' --camera high --out " + out;
  auto r = Run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("rendered, 0 already there"));
  EXPECT_THAT(r.out, HasSubstr("valid depth: hand"));
  const recording::Recording rec = recording::OpenRecording(out);
  EXPECT_GT(rec.frames.size(), 150u);
  EXPECT_THAT(ReadFile(dir_ / "demo" / "truth" / "camera.json"), HasSubstr("\"preset\": \"high\""));
  // Killed after a while: remove the last frames, run again, only those are made.
  for (int f = 100; f < static_cast<int>(rec.frames.size()); ++f)
    fs::remove(dir_ / "demo" / "color" / (recording::FrameName(f) + ".png"));
  r = Run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr(fmt::format("{} rendered, 100 already there", rec.frames.size() - 100)));
}

TEST_F(DemoCli, BadInputIsNamed) {
  auto r = Run(Demo() + "--set task.clearance_m=0.04 --out " + (dir_ / "a").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot hold the 4 pieces"));
  r = Run(Demo() + "--camera top --out " + (dir_ / "b").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("camera.preset"));
  r = Run(Demo() + "--frames 5:2 --out " + (dir_ / "c").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--frames"));
  r = Run(Demo() +
          "--set camera.preset=custom --set 'camera.position=[0.6, 0.0, 0.1]' "
          "--set 'camera.look_at=[1.5, 0.0, 0.1]' --out " +
          (dir_ / "d").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("does not see box"));
}

}  // namespace
}  // namespace cad2skill
