// Recordings: a written recording reads back bit for bit; missing frames, bad timestamps and
// bad intrinsics are reported with the file and the frames.
#include "recording/recording.h"

#include <unistd.h>

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/io.h"
#include "tests/support/test_dir.h"

namespace cad2skill::recording {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = cad2skill::testing::FreshTestDir("cad2skill_rec", /*create=*/false);
  }
  void TearDown() override { fs::remove_all(dir_); }

  StreamIntrinsics Intrinsics() const {
    StreamIntrinsics in;
    in.camera.width = 32;
    in.camera.height = 24;
    in.camera.fx = 30.5;
    in.camera.fy = 31.25;
    in.camera.cx = 15.75;
    in.camera.cy = 11.5;
    in.coeffs = {0.1, -0.02, 0.001, 0.0005, 0.003};
    in.depth_scale = 0.00025;
    return in;
  }
  // Three frames with distinct pixel values.
  void Write() {
    RecordingWriter w(dir_, Intrinsics());
    for (int f = 0; f < 3; ++f) {
      Image<std::uint8_t> c(32, 24, 3);
      Image<std::uint16_t> d(32, 24, 1);
      for (int y = 0; y < 24; ++y) {
        for (int x = 0; x < 32; ++x) {
          for (int k = 0; k < 3; ++k)
            c.at(x, y, k) = static_cast<std::uint8_t>(x * 7 + y + k * 50 + f);
          d.at(x, y) = static_cast<std::uint16_t>(x == 3 ? 0 : 1000 * f + 40 * y + x);
        }
      }
      w.WriteFrame(f, c, d);
    }
    w.Finish({0.0, 1.0 / 30, 2.0 / 30});
  }
  fs::path dir_;
};

TEST_F(RecordingTest, RoundTrip) {
  Write();
  const Recording rec = OpenRecording(dir_);
  ASSERT_EQ(rec.frames.size(), 3u);
  EXPECT_NEAR(rec.fps(), 30.0, 1e-3);
  EXPECT_EQ(rec.intrinsics.camera.width, 32);
  EXPECT_DOUBLE_EQ(rec.intrinsics.camera.fy, 31.25);
  EXPECT_DOUBLE_EQ(rec.intrinsics.camera.cx, 15.75);
  EXPECT_DOUBLE_EQ(rec.intrinsics.coeffs[4], 0.003);
  EXPECT_DOUBLE_EQ(rec.intrinsics.depth_scale, 0.00025);
  EXPECT_EQ(rec.intrinsics.model, "brown_conrady");
  for (int f = 0; f < 3; ++f) {
    const auto c = ReadColor(rec, rec.frames[static_cast<std::size_t>(f)]);
    const auto d = ReadDepthRaw(rec, rec.frames[static_cast<std::size_t>(f)]);
    const auto m = ReadDepthMetres(rec, rec.frames[static_cast<std::size_t>(f)]);
    EXPECT_EQ(c.at(5, 6, 2), static_cast<std::uint8_t>(5 * 7 + 6 + 100 + f));
    EXPECT_EQ(d.at(9, 10), 1000 * f + 400 + 9);
    EXPECT_EQ(d.at(3, 10), 0);
    EXPECT_FLOAT_EQ(m.at(9, 10), static_cast<float>((1000 * f + 409) * 0.00025));
  }
  EXPECT_THAT(ReadFile(dir_ / "intrinsics.json"), HasSubstr("\"ppx\": 15.75"));
}

TEST_F(RecordingTest, MissingFramesAreNamed) {
  Write();
  fs::remove(dir_ / "depth" / "000001.png");
  try {
    OpenRecording(dir_);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("frames without depth: [1]"));
    EXPECT_THAT(e.what(), HasSubstr("3 colour and 2 depth"));
  }
  fs::remove(dir_ / "color" / "000001.png");
  EXPECT_THROW(
      {
        try {
          OpenRecording(dir_);
        } catch (const Error& e) {
          EXPECT_THAT(e.what(), HasSubstr("missing from the sequence: [1]"));
          throw;
        }
      },
      Error);
}

TEST_F(RecordingTest, BadTimestampsAndIntrinsics) {
  Write();
  WriteFileAtomic(dir_ / "timestamps.csv", "frame,timestamp_s\n0,0\n1,0.5\n2,0.25\n");
  EXPECT_THAT([&] { OpenRecording(dir_); },
              ::testing::ThrowsMessage<Error>(HasSubstr("do not increase at frame 2")));
  WriteFileAtomic(dir_ / "timestamps.csv", "frame,timestamp_s\n0,0\n1,x\n2,0.25\n");
  EXPECT_THAT([&] { OpenRecording(dir_); },
              ::testing::ThrowsMessage<Error>(HasSubstr("timestamps.csv:3: expected")));
  WriteFileAtomic(dir_ / "timestamps.csv", "frame,timestamp_s\n0,0\n1,0.1\n");
  EXPECT_THAT([&] { OpenRecording(dir_); },
              ::testing::ThrowsMessage<Error>(HasSubstr("without a timestamp: [2]")));
  WriteFileAtomic(dir_ / "intrinsics.json", R"({"width": 32, "height": 24, "fx": 1, "fy": 1,
      "ppx": 1, "ppy": 1})");
  EXPECT_THAT([&] { OpenRecording(dir_); },
              ::testing::ThrowsMessage<Error>(HasSubstr("missing key 'depth_scale'")));
  WriteFileAtomic(dir_ / "timestamps.csv", "frame,timestamp_s\n0,0\n1,0.1\n2,0.2\n");
  WriteFileAtomic(dir_ / "intrinsics.json", R"({"width": 64, "height": 24, "fx": 1, "fy": 1,
      "ppx": 1, "ppy": 1, "depth_scale": 0.001})");
  const Recording rec = OpenRecording(dir_);
  EXPECT_THAT([&] { ReadColor(rec, rec.frames[0]); },
              ::testing::ThrowsMessage<Error>(HasSubstr("32x24, but intrinsics.json says 64x24")));
}

TEST_F(RecordingTest, ColourFromAVideoBesideADepthFolder) {
  Write();
  // Three flat colour frames as an MJPEG AVI (OpenCV's built-in writer), no timestamps.csv.
  {
    cv::VideoWriter video((dir_ / "color.avi").string(),
                          cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0, cv::Size(32, 24));
    ASSERT_TRUE(video.isOpened());
    for (int f = 0; f < 3; ++f) {
      cv::Mat m(24, 32, CV_8UC3);
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 32; ++x)
          for (int k = 0; k < 3; ++k)
            m.at<cv::Vec3b>(y, x)[2 - k] = static_cast<std::uint8_t>(60 + 40 * f + k * 30);
      video.write(m);
    }
  }
  fs::remove_all(dir_ / "color");
  fs::remove(dir_ / "timestamps.csv");
  const Recording rec = OpenRecording(dir_);
  ASSERT_EQ(rec.frames.size(), 3u);
  EXPECT_NEAR(rec.fps(), 15.0, 1e-6);
  // Out of order, then in order: JPEG keeps flat colours within a few levels.
  for (int f : {2, 0, 1, 2}) {
    const auto c = ReadColor(rec, rec.frames[static_cast<std::size_t>(f)]);
    EXPECT_NEAR(c.at(10, 10, 0), 60 + 40 * f, 4) << f;
    EXPECT_NEAR(c.at(10, 10, 2), 60 + 40 * f + 60, 4) << f;
  }
  EXPECT_EQ(ReadDepthRaw(rec, rec.frames[1]).at(9, 10), 1000 + 409);
  fs::remove(dir_ / "depth" / "000002.png");
  EXPECT_THAT(
      [&] { OpenRecording(dir_); },
      ::testing::ThrowsMessage<Error>(HasSubstr("3 colour (color.avi) and 2 depth frames")));
}

}  // namespace
}  // namespace cad2skill::recording
