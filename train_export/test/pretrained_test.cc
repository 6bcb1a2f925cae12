#include "train_export/pretrained.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/io.h"
#include "core/sha256.h"

namespace cad2skill::train_export {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// A models folder of its own: a weights file and a manifest that matches it.
class ModelsDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cad2skill_models_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ::setenv("CAD2SKILL_MODELS_DIR", dir_.c_str(), 1);
    weights_ = dir_ / "yolov8n-obb-shapes.pt";
    WriteFileAtomic(weights_, "weights bytes");
    WriteManifest(Sha256Hex("weights bytes"), 13);
  }
  void TearDown() override {
    ::unsetenv("CAD2SKILL_MODELS_DIR");
    fs::remove_all(dir_);
  }
  void WriteManifest(const std::string& sha, std::uint64_t bytes) {
    WriteFileAtomic(dir_ / "yolov8n-obb-shapes.json",
                    fmt::format(R"({{"file": "yolov8n-obb-shapes.pt", "sha256": "{}", "bytes": {},
                                   "model": "n", "classes": ["a", "b"]}})",
                                sha, bytes));
  }
  fs::path dir_, weights_;
};

TEST_F(ModelsDirTest, NamesResolve) {
  EXPECT_EQ(ModelsDir(), dir_);
  EXPECT_EQ(ResolveStartWeights("pretrained", "n"), weights_);
  EXPECT_EQ(ResolveStartWeights("auto", "n"), weights_);
  EXPECT_EQ(ResolveStartWeights("none", "n"), fs::path());
  EXPECT_EQ(ResolveStartWeights("", "n"), fs::path());
  EXPECT_EQ(ResolveStartWeights("auto", "s"), fs::path()) << "no weights ship for s: random";
  EXPECT_THAT([] { ResolveStartWeights("pretrained", "s"); },
              ThrowsMessage<Error>(HasSubstr("no pretrained weights for model 's'")));
  EXPECT_EQ(ResolveStartWeights(weights_.string(), "n"), weights_);
  EXPECT_THAT([&] { ResolveStartWeights((dir_ / "missing.pt").string(), "n"); },
              ThrowsMessage<Error>(HasSubstr("missing.pt: no such checkpoint")));
  const auto m = ReadManifest(dir_ / "yolov8n-obb-shapes.json");
  EXPECT_EQ(m.classes.size(), 2u);
}

TEST_F(ModelsDirTest, ADamagedFileOrManifestIsRefused) {
  WriteFileAtomic(weights_, "weights bytez");  // same size, another sha256
  EXPECT_THAT([] { ResolveStartWeights("pretrained", "n"); },
              ThrowsMessage<Error>(HasSubstr("a damaged or replaced file")));
  WriteManifest(Sha256Hex("weights bytez"), 12);  // the right sha, the wrong size
  EXPECT_THROW(ResolveStartWeights("auto", "n"), Error);
  WriteFileAtomic(dir_ / "yolov8n-obb-shapes.json", "{\"file\": 3}");
  EXPECT_THAT([] { ResolveStartWeights("pretrained", "n"); },
              ThrowsMessage<Error>(HasSubstr("not a model manifest")));
  fs::remove(dir_ / "yolov8n-obb-shapes.json");
  EXPECT_THAT([] { ResolveStartWeights("pretrained", "n"); },
              ThrowsMessage<Error>(HasSubstr("model manifest not found")));
}

// The weights that ship in the repository match their manifest, and fit the size limit.
TEST(ShippedWeights, MatchTheirManifest) {
  ::unsetenv("CAD2SKILL_MODELS_DIR");
  const fs::path weights = PretrainedWeightsPath("n");
  ASSERT_TRUE(fs::exists(weights)) << weights;
  fs::path json = weights;
  json.replace_extension(".json");
  const auto m = ReadManifest(json);
  EXPECT_EQ(m.file, weights.filename().string());
  EXPECT_EQ(Sha256File(weights), m.sha256);
  EXPECT_EQ(fs::file_size(weights), m.bytes);
  EXPECT_LE(m.bytes, 15u << 20);
  EXPECT_NO_THROW(VerifyAgainstManifest(weights));
}

}  // namespace
}  // namespace cad2skill::train_export
