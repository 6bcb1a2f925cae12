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

namespace cad2skill::recording {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class BagTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cad2skill_bag_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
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

// A RealSense-layout bag: depth camera (the reference) 64x48, colour camera 80x60 with its own
// intrinsics, 15 mm to the depth camera's right. Depth: a wall at 1.2 m with a square at 0.5 m.
struct SyntheticBag {
  CameraIntrinsics depth_camera, color_camera;
  Eigen::Isometry3d ref_from_color = Eigen::Isometry3d::Identity();
  int frames = 12;
  std::vector<int> drop_depth;

  SyntheticBag() {
    depth_camera.width = 64;
    depth_camera.height = 48;
    depth_camera.fx = depth_camera.fy = 50;
    depth_camera.cx = 31.5;
    depth_camera.cy = 23.5;
    color_camera.width = 80;
    color_camera.height = 60;
    color_camera.fx = 70;
    color_camera.fy = 71;
    color_camera.cx = 40.2;
    color_camera.cy = 29.7;
    ref_from_color.translation() = Eigen::Vector3d(0.015, 0, 0);
  }
  static std::uint16_t Depth(int x, int y) {
    return (x >= 24 && x < 40 && y >= 16 && y < 32) ? 500 : 1200;
  }
  void Write(const fs::path& file, BagCompression compression) const {
    BagWriter w(file, compression, 64 * 1024);
    const auto depth =
        w.AddConnection("/device_0/sensor_0/Depth_0/image/data", "sensor_msgs/Image");
    const auto depth_info =
        w.AddConnection("/device_0/sensor_0/Depth_0/info/camera_info", "sensor_msgs/CameraInfo");
    const auto color =
        w.AddConnection("/device_0/sensor_1/Color_0/image/data", "sensor_msgs/Image");
    const auto color_info =
        w.AddConnection("/device_0/sensor_1/Color_0/info/camera_info", "sensor_msgs/CameraInfo");
    const auto tf = w.AddConnection("/device_0/sensor_1/Color_0/tf/0", "geometry_msgs/Transform");
    const auto units =
        w.AddConnection("/device_0/sensor_0/option/Depth Units/value", "std_msgs/Float32");
    w.Write(depth_info, 0, CameraInfoMessage(depth_camera, {0, 0, 0, 0, 0}));
    w.Write(color_info, 0, CameraInfoMessage(color_camera, {0.1, -0.2, 0.001, 0.002, 0.03}));
    w.Write(tf, 0, TransformMessage(ref_from_color));
    w.Write(units, 0, Float32Message(0.001f));
    std::vector<std::uint16_t> d(
        static_cast<std::size_t>(depth_camera.width * depth_camera.height));
    for (int y = 0; y < depth_camera.height; ++y)
      for (int x = 0; x < depth_camera.width; ++x)
        d[static_cast<std::size_t>(y * depth_camera.width + x)] = Depth(x, y);
    for (int i = 0; i < frames; ++i) {
      const std::uint64_t t = 5000000000ull + 33333333ull * static_cast<std::uint64_t>(i);
      std::vector<std::uint8_t> rgb(
          static_cast<std::size_t>(color_camera.width * color_camera.height * 3));
      for (std::size_t k = 0; k < rgb.size(); ++k) rgb[k] = static_cast<std::uint8_t>(k * 7 + i);
      w.Write(color, t,
              ImageMessage(t, "rgb8", color_camera.width, color_camera.height, 3, rgb.data()));
      if (std::find(drop_depth.begin(), drop_depth.end(), i) == drop_depth.end())
        w.Write(depth, t + 2000000,
                ImageMessage(t + 2000000, "16UC1", depth_camera.width, depth_camera.height, 2,
                             d.data()));
    }
    w.Close();
  }
};

TEST_F(BagTest, RealSenseBagOpensWithDepthRegisteredToColour) {
  const SyntheticBag synth;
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
  const SyntheticBag synth;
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
  SyntheticBag synth;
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
