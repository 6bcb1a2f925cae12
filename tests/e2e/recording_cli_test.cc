// End-to-end: `cad2skill recording info` and `convert` on a RealSense-layout bag: the info names
// the source, frames, rate and the registration; converted to a folder and back to a bag, the
// frames are the same bytes as read from the original bag.
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "recording/recording.h"
#include "tests/support/cli_runner.h"
#include "tests/support/synthetic_bag.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(RecordingCli, InfoAndConvertRoundTripABag) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("cad2skill_e2e_rec_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  const testing::SyntheticBag synth;
  synth.Write(dir / "take.bag", recording::BagCompression::kLz4);

  auto r = testing::RunCli(dir, fmt::format("recording info {}/take.bag", dir.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("RealSense bag"));
  EXPECT_THAT(r.out, HasSubstr("12 frames, 30.00 FPS"));
  EXPECT_THAT(r.out, HasSubstr("80x60, fx 70.00"));
  EXPECT_THAT(r.out, HasSubstr("registered to colour (baseline 15.0 mm)"));
  EXPECT_THAT(r.out, HasSubstr("valid depth"));

  r = testing::RunCli(dir,
                      fmt::format("recording convert {0}/take.bag --out {0}/folder", dir.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  r = testing::RunCli(
      dir, fmt::format("recording convert {0}/folder --out {0}/again.bag", dir.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  r = testing::RunCli(dir, fmt::format("recording info {}/again.bag", dir.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("depth already aligned to colour"));

  const auto bag = recording::OpenRecording(dir / "take.bag");
  const auto folder = recording::OpenRecording(dir / "folder");
  const auto again = recording::OpenRecording(dir / "again.bag");
  ASSERT_EQ(folder.frames.size(), 12u);
  ASSERT_EQ(again.frames.size(), 12u);
  for (const std::size_t i : {0u, 7u}) {
    EXPECT_TRUE(recording::ReadColor(bag, bag.frames[i]) ==
                recording::ReadColor(folder, folder.frames[i]));
    EXPECT_TRUE(recording::ReadDepthRaw(bag, bag.frames[i]) ==
                recording::ReadDepthRaw(folder, folder.frames[i]));
    EXPECT_TRUE(recording::ReadDepthRaw(again, again.frames[i]) ==
                recording::ReadDepthRaw(folder, folder.frames[i]));
  }
  EXPECT_NEAR(folder.frames[5].timestamp_s, bag.frames[5].timestamp_s, 1e-6);

  r = testing::RunCli(dir, fmt::format("recording info {}/none.bag", dir.string()));
  EXPECT_EQ(r.code, 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cad2skill
