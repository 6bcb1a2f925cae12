// End-to-end runs of the `cad2skill` binary as a user types it.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/io.h"
#include "scene/scene_record.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_dir.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using Result = testing::CliResult;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_e2e"); }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) { return testing::RunCli(dir_, args); }

  static std::string Paper() { return std::string(CAD2SKILL_SOURCE_DIR) + "/configs/paper.yaml"; }

  fs::path dir_;
};

TEST_F(Cli, HelpAndUsageExitCodes) {
  EXPECT_EQ(Run("--help").code, 0);
  for (const char* sub : {"validate-config", "mesh-info", "drop", "version"}) {
    const Result r = Run(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_THAT(r.out, HasSubstr("Usage")) << sub;
  }
  EXPECT_EQ(Run("").code, 2);                // no subcommand
  const Result unknown = Run("frobnicate");  // unknown subcommand: named, with the commands
  EXPECT_EQ(unknown.code, 2);
  EXPECT_THAT(unknown.err, HasSubstr("unknown command 'frobnicate' (commands: validate-config,"));
  EXPECT_EQ(Run("drop --scenes 2").code, 2);  // missing required flags
  const Result bad_level = Run("--log-level loud version");
  EXPECT_EQ(bad_level.code, 2);
  EXPECT_THAT(bad_level.err, HasSubstr("unknown log level 'loud'"));
  EXPECT_THAT(Run("version").out, HasSubstr("cad2skill 0.1.0"));
}

// Counts a user types are bounded before anything is allocated for them.
TEST_F(Cli, TypedCountsAreBounded) {
  const std::string out = " --out " + (dir_ / "x").string();
  for (const std::string& args :
       {"generate --config " + Paper() + " --scenes 2000000000" + out,
        "generate --config " + Paper() + " --scenes 1 --views 2000000000" + out,
        "generate --config " + Paper() + " --scenes 1 --spp 0" + out,
        "drop --config " + Paper() + " --scenes 1 --jobs 0" + out,
        "train --data d.yaml --epochs 2000000000" + out, "train --data d.yaml --batch 0" + out,
        "train --data d.yaml --imgsz 100000" + out, "train --data d.yaml --lr0 nan" + out,
        "train --data d.yaml --mosaic 5" + out, "train --data d.yaml --fliplr -3" + out,
        "detect --model m.onnx s.png --conf nan" + out, "detect --model m.onnx s.png --iou 7" + out,
        "detect --model m.onnx s.png --max-det -1" + out,
        "export --from bop d --val-fraction 1000000" + out,
        "dmp fit --csv " + Paper() + " --ridge -1" + out}) {
    const Result r = Run(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_THAT(r.err, HasSubstr("not in range")) << args;
  }
  const Result r = Run("generate --config " + Paper() + " --scenes 1 --size 100000x100000" + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--size: 100000x100000: each side at most 16384 pixels"));
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(Cli, ValidateConfigReportsEveryProblemWithItsLocation) {
  EXPECT_EQ(Run("validate-config -q " + Paper()).code, 0);
  WriteFileAtomic(dir_ / "bad.yaml",
                  "seed: -3\n"
                  "objects:\n"
                  "  - {name: a, mesh: a.obj, unit: furlong}\n"
                  "drop:\n"
                  "  step_hz: 0\n"
                  "  solver_iters: 10\n");
  const Result r = Run("validate-config " + (dir_ / "bad.yaml").string());
  EXPECT_EQ(r.code, 1);
  const std::string f = (dir_ / "bad.yaml").string();
  EXPECT_THAT(r.err, HasSubstr("invalid config (5 problems)"));
  EXPECT_THAT(r.err, HasSubstr(f + ":1:7: seed: expected a non-negative integer, got '-3'"));
  EXPECT_THAT(r.err,
              HasSubstr(f + ":3:21: objects[0].mesh: no such file: " + (dir_ / "a.obj").string()));
  EXPECT_THAT(r.err,
              HasSubstr(f + ":3:34: objects[0].unit: 'furlong' is not one of: mm, cm, m, in"));
  EXPECT_THAT(r.err, HasSubstr(f + ":5:12: drop.step_hz: 0 is out of range [30, 100000]"));
  EXPECT_THAT(r.err, HasSubstr(f + ":6:3: drop.solver_iters: unknown key (valid keys: "));
  const Result o = Run("validate-config -q " + Paper() + " --set drop.step_hz=fast");
  EXPECT_EQ(o.code, 1);
  EXPECT_THAT(o.err,
              HasSubstr("--set drop.step_hz=fast: drop.step_hz: expected a number, got 'fast'"));
  const Result missing = Run("validate-config " + (dir_ / "none.yaml").string());
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("none.yaml: cannot open config file (no such file)"));
}

TEST_F(Cli, MeshInfo) {
  const Result r =
      Run("mesh-info " + std::string(CAD2SKILL_SOURCE_DIR) + "/assets/objects/blue_box.obj");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("size_m: [0.2, 0.15, 0.08]"));
  EXPECT_THAT(r.out, HasSubstr("closed: true"));
  EXPECT_THAT(r.out, HasSubstr("materials:\n  - name: "));  // OBJ without an MTL: the default
  const Result missing = Run("mesh-info /nonexistent/part.stl");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("/nonexistent/part.stl: mesh file not found"));
}

TEST_F(Cli, DropWritesScenesAndResumesAndIsIndependentOfJobsAndSplits) {
  const auto a = dir_ / "a", b = dir_ / "b", c = dir_ / "c";
  const std::string common = "drop --config " + Paper() + " --set drop.max_time_s=4 ";
  Result r = Run(common + "--scenes 3 -j 1 --out " + a.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("3 scene(s)"));
  for (int i = 0; i < 3; ++i) {
    const auto s = scene::ReadSceneFile(a / fmt::format("scene_{:04d}.json", i));
    EXPECT_EQ(s.index, i);
    EXPECT_GE(s.instances.size(), 18u);
    EXPECT_EQ(s.objects.size(), 6u);
  }
  EXPECT_TRUE(fs::exists(a / "config.resolved.yaml"));
  EXPECT_THAT(ReadFile(a / "manifest.json"), HasSubstr("\"config_hash\""));

  // Two threads, and the same scenes as two separate runs, give the same bytes.
  ASSERT_EQ(Run(common + "--scenes 3 -j 2 --out " + b.string()).code, 0);
  ASSERT_EQ(Run(common + "--scenes 1 --first-scene 2 --out " + c.string()).code, 0);
  ASSERT_EQ(Run(common + "--scenes 2 --first-scene 0 --out " + c.string()).code, 0);
  for (int i = 0; i < 3; ++i) {
    const std::string name = fmt::format("scene_{:04d}.json", i);
    EXPECT_EQ(ReadFile(a / name), ReadFile(b / name)) << name;
    EXPECT_EQ(ReadFile(a / name), ReadFile(c / name)) << name;
  }

  // An interrupted run resumes: finished scenes are kept, missing ones are made again.
  fs::remove(a / "scene_0001.json");
  const auto kept = fs::last_write_time(a / "scene_0000.json");
  r = Run(common + "--scenes 3 --out " + a.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("(1 written, 2 already there)"));
  EXPECT_EQ(fs::last_write_time(a / "scene_0000.json"), kept);
  EXPECT_EQ(ReadFile(a / "scene_0001.json"), ReadFile(b / "scene_0001.json"));

  // A different config does not reuse the scenes.
  r = Run("drop --config " + Paper() + " --set drop.max_time_s=4 --set seed=2 --scenes 1 --out " +
          a.string());
  EXPECT_THAT(r.out, HasSubstr("(1 written, 0 already there)"));
}

TEST_F(Cli, DropFailsClearlyOnABrokenMesh) {
  WriteFileAtomic(dir_ / "broken.stl", "solid x\nfacet nonsense\n");
  WriteFileAtomic(dir_ / "c.yaml", "objects:\n  - {name: part, mesh: broken.stl}\n");
  const Result r = Run("drop --config " + (dir_ / "c.yaml").string() + " --scenes 1 --out " +
                       (dir_ / "out").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("object 'part': " + (dir_ / "broken.stl").string()));
}

}  // namespace
}  // namespace cad2skill
