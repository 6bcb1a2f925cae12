// ROS bags and RealSense .bag recordings: messages round-trip through every chunk compression;
// a RealSense-layout bag opens as a recording with its depth registered to colour at the pixels
// the extrinsics predict; missing frames, truncated files and foreign files are reported.
#include "recording/bag.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "recording/realsense_bag.h"
#include "recording/recording.h"
#include "tests/support/synthetic_bag.h"
#include "tests/support/test_dir.h"

namespace cad2skill::recording {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class BagTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_bag"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::vector<std::uint8_t> Payload(int i, std::size_t n) {
  std::mt19937 rng(static_cast<unsigned>(i));
  std::vector<std::uint8_t> v(n);
  for (auto& b : v) b = static_cast<std::uint8_t>(rng() % 7);  // compressible
  return v;
}

TEST_F(BagTest, MessagesRoundTripWithEveryCompression) {
  for (const auto compression :
       {BagCompression::kNone, BagCompression::kBz2, BagCompression::kLz4}) {
    const fs::path file = dir_ / "a.bag";
    {
      BagWriter w(file, compression, 10000);  // several chunks
      const auto a = w.AddConnection("/a", "std_msgs/String");
      const auto b = w.AddConnection("/b", "sensor_msgs/Image");
      for (int i = 0; i < 40; ++i) {
        w.Write(a, 1000000000ull + 33333333ull * i, Payload(i, 100));
        w.Write(b, 1000000000ull + 33333333ull * i + 1000, Payload(1000 + i, 3000));
      }
      w.Close();
    }
    BagReader r(file);
    ASSERT_EQ(r.connections().size(), 2u);
    EXPECT_EQ(r.connections()[1].topic, "/b");
    EXPECT_EQ(r.connections()[1].type, "sensor_msgs/Image");
    ASSERT_EQ(r.messages(0).size(), 40u);
    ASSERT_EQ(r.messages(1).size(), 40u);
    EXPECT_GT(r.messages(1).back().chunk_pos, r.messages(1).front().chunk_pos);
    for (int i = 39; i >= 0; --i) {  // out of order: chunks re-read
      EXPECT_EQ(r.Read(r.messages(0)[static_cast<std::size_t>(i)]), Payload(i, 100));
      EXPECT_EQ(r.Read(r.messages(1)[static_cast<std::size_t>(i)]), Payload(1000 + i, 3000));
      EXPECT_EQ(r.messages(1)[static_cast<std::size_t>(i)].time_ns,
                1000000000ull + 33333333ull * static_cast<std::uint64_t>(i) + 1000);
    }
  }
}

TEST_F(BagTest, ForeignTruncatedAndUnindexedFilesAreReported) {
  const fs::path text = dir_ / "x.bag";
  std::ofstream(text) << "hello";
  EXPECT_THAT([&] { BagReader r(text); },
              ::testing::ThrowsMessage<Error>(HasSubstr("not a ROS bag")));
  const fs::path file = dir_ / "a.bag";
  {
    BagWriter w(file, BagCompression::kNone);
    const auto a = w.AddConnection("/a", "std_msgs/String");
    for (int i = 0; i < 10; ++i) w.Write(a, 1000ull * i, Payload(i, 1000));
    w.Close();
  }
  // Cut inside the chunk: the header's index position is now past the end.
  fs::resize_file(file, 4096 + 13 + 3000);
  EXPECT_THAT([&] { BagReader r(file); },
              ::testing::ThrowsMessage<Error>(HasSubstr("has no index")));
  EXPECT_THAT([&] { BagReader r(dir_ / "missing.bag"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("cannot be opened")));
}

TEST_F(BagTest, RealSenseBagOpensWithDepthRegisteredToColour) {
  const testing::SyntheticBag synth;
  const fs::path file = dir_ / "demo.bag";
  synth.Write(file, BagCompression::kLz4);
  const Recording rec = OpenRecording(file);
  ASSERT_EQ(rec.frames.size(), 12u);
  EXPECT_EQ(rec.intrinsics.camera.width, 80);
  EXPECT_DOUBLE_EQ(rec.intrinsics.camera.fy, 71);
  EXPECT_DOUBLE_EQ(rec.intrinsics.coeffs[1], -0.2);
  EXPECT_NEAR(rec.intrinsics.depth_scale, 0.001, 1e-9);
  EXPECT_NEAR(rec.fps(), 30.0, 0.01);
  EXPECT_NEAR(rec.frames[3].timestamp_s, 0.1, 1e-6);

  const auto color = ReadColor(rec, rec.frames[3]);
  ASSERT_EQ(color.width(), 80);
  EXPECT_EQ(color.at(5, 2, 1), static_cast<std::uint8_t>(((2 * 80 + 5) * 3 + 1) * 7 + 3));

  const auto depth = ReadDepthMetres(rec, rec.frames[3]);
  ASSERT_EQ(depth.width(), 80);
  ASSERT_EQ(depth.height(), 60);
  // The square's centre and a wall point, predicted through both cameras.
  const Eigen::Isometry3d color_from_ref = synth.ref_from_color.inverse();
  for (const auto& [px, py, z] : {std::tuple{31.5, 23.5, 0.5}, std::tuple{8.0, 8.0, 1.2}}) {
    const Eigen::Vector2d uv =
        *synth.color_camera.Project(color_from_ref * synth.depth_camera.Unproject(px, py, z));
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    EXPECT_NEAR(depth.at(u, v), z, 1e-3) << u << "," << v;
  }
  // The square's edge moved by the baseline: 15 mm at 0.5 m is 2.1 colour pixels.
  const Eigen::Vector2d edge =
      *synth.color_camera.Project(color_from_ref * synth.depth_camera.Unproject(23.5, 23.5, 0.5));
  const int row = static_cast<int>(std::lround(edge.y()));
  EXPECT_NEAR(depth.at(static_cast<int>(std::ceil(edge.x())) + 1, row), 0.5, 1e-3);
  EXPECT_NEAR(depth.at(static_cast<int>(std::floor(edge.x())) - 2, row), 1.2, 1e-3);
  EXPECT_LT(edge.x(), (23.5 - 31.5) * 70.0 / 50 + 40.2 - 2.0) << "shifted left by the baseline";
  // No holes inside the square after registration (each depth pixel fills its footprint).
  int holes = 0;
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) holes += depth.at(x, y) == 0;
  EXPECT_LT(holes, 80 * 4) << "only the border left uncovered by the narrower depth view";
}

TEST_F(BagTest, SameFramesWhateverTheCompression) {
  const testing::SyntheticBag synth;
  synth.Write(dir_ / "none.bag", BagCompression::kNone);
  synth.Write(dir_ / "bz2.bag", BagCompression::kBz2);
  const Recording a = OpenRecording(dir_ / "none.bag"), b = OpenRecording(dir_ / "bz2.bag");
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); i += 5) {
    EXPECT_TRUE(ReadColor(a, a.frames[i]) == ReadColor(b, b.frames[i]));
    EXPECT_TRUE(ReadDepthRaw(a, a.frames[i]) == ReadDepthRaw(b, b.frames[i]));
  }
}

TEST_F(BagTest, DroppedDepthFramesAreListed) {
  testing::SyntheticBag synth;
  synth.drop_depth = {5, 7};
  synth.Write(dir_ / "gaps.bag", BagCompression::kNone);
  EXPECT_THAT(
      [&] { OpenRecording(dir_ / "gaps.bag"); },
      ::testing::ThrowsMessage<Error>(HasSubstr("colour frames [5, 7] have no depth frame")));
}

TEST_F(BagTest, ABagWithoutCameraStreamsNamesItsTopics) {
  const fs::path file = dir_ / "other.bag";
  {
    BagWriter w(file, BagCompression::kNone);
    w.Write(w.AddConnection("/chatter", "std_msgs/String"), 1, Payload(1, 10));
    w.Close();
  }
  EXPECT_THAT([&] { OpenRecording(file); },
              ::testing::ThrowsMessage<Error>(HasSubstr("no colour stream")));
  EXPECT_THAT([&] { OpenRecording(file); }, ::testing::ThrowsMessage<Error>(HasSubstr("/chatter")));
}

}  // namespace
}  // namespace cad2skill::recording
