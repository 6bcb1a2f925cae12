// The CAD-to-detector chain from the CLI: generate a tiny dataset of the built-in objects,
// train on it, export the checkpoint, validate and detect with the exported ONNX.
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/io.h"
#include "tests/support/cli_runner.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(TrainCli, GenerateTrainExportValDetect) {
  const fs::path dir =
      fs::temp_directory_path() / ("cad2skill_train_cli_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto run = [&](const std::string& args) { return testing::RunCli(dir, args); };
  auto r = run(fmt::format(
      "generate --config {}/configs/paper.yaml --set drop.max_time_s=4 --set "
      "camera.min_visible_instances=1 "
      "--set dataset.val_fraction=0.5 --scenes 2 --views 2 --spp 2 --size 128x96 --out {}",
      CAD2SKILL_SOURCE_DIR, (dir / "data").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  r = run(fmt::format("train --data {} --epochs 2 --imgsz 64 --batch 2 --model t --out {}",
                      (dir / "data/data.yaml").string(), (dir / "run").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("2 epoch(s)"));
  EXPECT_THAT(r.err, HasSubstr("train: epoch 1/2 batch 1/"));
  EXPECT_THAT(r.err, HasSubstr("train: epoch 2/2 done"));
  for (const char* f : {"run/best.onnx", "run/weights/best.pt", "run/weights/last.pt",
                        "run/results.csv", "run/loss.png", "run/metrics.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  r = run(fmt::format("export --weights {} --out {}", (dir / "run/weights/last.pt").string(),
                      (dir / "last.onnx").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadFile(dir / "last.onnx"), ReadFile(dir / "run/last.onnx"));
  // Start weights: the EMA weights alone, a fraction of the checkpoint, that a run starts from.
  r = run(fmt::format("export --weights {} --out {}", (dir / "run/weights/last.pt").string(),
                      (dir / "start.pt").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(fs::file_size(dir / "start.pt"), fs::file_size(dir / "run/weights/last.pt") / 2);
  r =
      run(fmt::format("train --data {} --epochs 1 --imgsz 64 --batch 2 --model t --max-batches 1 "
                      "--weights {} --out {}",
                      (dir / "data/data.yaml").string(), (dir / "start.pt").string(),
                      (dir / "run_start").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("train: starting from " + (dir / "start.pt").string()));
  r = run(fmt::format("export --weights {} --out {}", (dir / "run/weights/last.pt").string(),
                      (dir / "x.txt").string()));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--out must end in .onnx"));
  r = run(
      fmt::format("train --data {} --epochs 1 --imgsz 64 --model t --weights pretrained --out {}",
                  (dir / "data/data.yaml").string(), (dir / "run_p").string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("no pretrained weights for model 't'"));
  r = run(fmt::format("val --model {} --data {} --out {}", (dir / "last.onnx").string(),
                      (dir / "data/data.yaml").string(), (dir / "val").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("mAP50-95"));
  EXPECT_TRUE(fs::exists(dir / "val/metrics.json"));
  r = run(fmt::format("detect --model {} {} --out {} --conf 0.001", (dir / "last.onnx").string(),
                      (dir / "data/images/val").string(), (dir / "det").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("frame(s)"));
  // Resuming a finished run trains nothing more and keeps its records.
  r = run(fmt::format("train --data {} --epochs 2 --imgsz 64 --batch 2 --model t --out {} --resume",
                      (dir / "data/data.yaml").string(), (dir / "run").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("2 epoch(s)"));
  // A checkpoint of another size cannot be resumed as this one.
  r = run(fmt::format("train --data {} --epochs 3 --imgsz 96 --model t --out {} --resume",
                      (dir / "data/data.yaml").string(), (dir / "run").string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("resume with the same --model, --imgsz and data"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cad2skill
