// The monocular depth model: a 1x1-convolution ONNX model whose output is an affine function of
// the red channel, on frames whose red channel encodes the true depth (or its inverse): the fit
// to the valid sensor depths recovers metric depth inside a hole, despite outliers; tracks use
// it for detections without sensor depth and flag them.
#include "trajectory/mono_depth.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/io.h"
#include "detect/onnx_builder.h"
#include "trajectory/tracks.h"

namespace cad2skill::trajectory {
namespace {

namespace fs = std::filesystem;
constexpr int kW = 64, kH = 48;

// Output = 2 * normalised red + 0.3 (any affine map will do), 1 x 1 x H x W.
fs::path RedChannelModel(const std::string& name) {
  detect::OnnxGraphBuilder b;
  b.Input("images", {1, 3, kH, kW});
  const std::string w = b.Initializer("w", {1, 3, 1, 1}, {2.0f, 0.0f, 0.0f});
  const std::string bias = b.Initializer("b", {1}, {0.3f});
  b.Node("Conv", {"images", w, bias}, {{"kernel_shape", std::vector<std::int64_t>{1, 1}}},
         {"depth"});
  b.Output("depth", {1, 1, kH, kW});
  const fs::path file =
      fs::temp_directory_path() / ("cad2skill_mono_" + std::to_string(::getpid()) + name + ".onnx");
  WriteFileAtomic(file, b.Serialize());
  return file;
}

// True depth: a slanted floor, 0.6 .. 1.4 m from top to bottom, plus a box at 0.5 m.
double TrueDepth(int x, int y) {
  if (x >= 20 && x < 36 && y >= 10 && y < 22) return 0.5;
  return 0.6 + 0.8 * y / (kH - 1.0);
}

struct Frame {
  Image<std::uint8_t> rgb{kW, kH, 3};
  Image<float> sensor{kW, kH, 1};
};

// Red = the depth (or 1/depth) mapped to 0..255; the sensor has a hole over the box and at the
// bottom, and a few wild values.
Frame MakeFrame(bool inverse) {
  Frame fr;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double z = TrueDepth(x, y);
      const double code = inverse ? (1.0 / z - 0.5) / 1.6 : (z - 0.4) / 1.2;  // in [0, 1]
      fr.rgb.at(x, y, 0) = static_cast<std::uint8_t>(std::lround(255 * code));
      fr.rgb.at(x, y, 1) = 77;
      fr.rgb.at(x, y, 2) = 9;
      // The sensor sees what the quantised colour encodes (the test is of the fit, not of 8 bits).
      const double zq = inverse ? 1.0 / (fr.rgb.at(x, y, 0) / 255.0 * 1.6 + 0.5)
                                : fr.rgb.at(x, y, 0) / 255.0 * 1.2 + 0.4;
      const bool hole = (x >= 18 && x < 38 && y >= 8 && y < 24) || y >= kH - 4;
      fr.sensor.at(x, y) = hole ? 0.0f : static_cast<float>(zq);
      if (!hole && (x * 7 + y * 3) % 97 == 0) fr.sensor.at(x, y) = 3.5f;  // outliers
    }
  return fr;
}

TEST(MonoDepth, ScaledToTheFramesValidDepthsFillsTheHole) {
  for (const bool inverse : {false, true}) {
    SCOPED_TRACE(inverse ? "inverse_depth" : "depth");
    MonoDepthOptions o;
    o.model = RedChannelModel(inverse ? "inv" : "dir");
    o.output = inverse ? "inverse_depth" : "depth";
    const MonoDepthModel model(o);
    const Frame fr = MakeFrame(inverse);
    MetricFit fit;
    const Image<float> metric = model.MetricDepth(fr.rgb, fr.sensor, &fit);
    ASSERT_EQ(metric.width(), kW);
    EXPECT_LT(fit.rms_m, 1e-3);
    EXPECT_GT(fit.points, 1000);
    EXPECT_NEAR(metric.at(28, 15), 0.5, 2e-3) << "inside the hole: the box";
    EXPECT_NEAR(metric.at(5, kH - 1), 1.4, 6e-3) << "the bottom rows without sensor depth";
    fs::remove(o.model);
  }
}

TEST(MonoDepth, TooFewValidDepthsAndBadModelsAreReported) {
  MonoDepthOptions o;
  o.model = RedChannelModel("few");
  const MonoDepthModel model(o);
  Frame fr = MakeFrame(false);
  fr.sensor = Image<float>(kW, kH, 1, 0.0f);
  EXPECT_THAT([&] { model.MetricDepth(fr.rgb, fr.sensor); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("0 valid depths")));
  fs::remove(o.model);
  o.model = "/nonexistent/glpn.onnx";
  EXPECT_THAT([&] { MonoDepthModel m(o); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("/nonexistent/glpn.onnx")));
  o.output = "disparity";
  EXPECT_THAT([&] { MonoDepthModel m(o); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("'disparity'")));
}

TEST(MonoDepth, TracksUseItWhereSensorDepthIsMissingAndFlagIt) {
  MonoDepthOptions o;
  o.model = RedChannelModel("tracks");
  const MonoDepthModel model(o);
  const Frame fr = MakeFrame(false);
  const CameraIntrinsics cam{kW, kH, 60.0, 60.0, 31.5, 23.5};
  const int n = 6;
  std::vector<double> t;
  std::vector<FrameDetections> dets(n);
  for (int f = 0; f < n; ++f) {
    t.push_back(f / 30.0);
    detect::Detection d;
    d.confidence = 0.9f;
    d.box.center = f < 3 ? Eigen::Vector2d(10, 30) : Eigen::Vector2d(28, 15);  // then the hole
    d.box.width = 10;
    d.box.height = 8;
    dets[static_cast<std::size_t>(f)].push_back(d);
  }
  int model_calls = 0;
  const auto sensor = [&](int) { return fr.sensor; };
  const auto model_depth = [&](int, const Image<float>& sensor_depth) {
    ++model_calls;
    return model.MetricDepth(fr.rgb, sensor_depth);
  };
  const auto tracks = BuildTracks({"box"}, dets, sensor, cam, t, {}, model_depth);
  const Track& tr = tracks[0];
  EXPECT_EQ(model_calls, 3) << "only frames with a detection lacking depth";
  EXPECT_EQ(tr.fill[1], Fill::kMeasured);
  EXPECT_EQ(tr.fill[4], Fill::kDepthModel);
  EXPECT_NEAR(tr.filled(4, 2), 0.5, 2e-3);
  EXPECT_EQ(std::string(FillName(tr.fill[4])), "depth_model");
  // Without the model the same frames are interpolated (here: carried from frame 2's depth).
  const auto plain = BuildTracks({"box"}, dets, sensor, cam, t, {});
  EXPECT_EQ(plain[0].fill[4], Fill::kDepthInterpolated);
  EXPECT_GT(std::abs(plain[0].filled(4, 2) - 0.5), 0.1);
  fs::remove(o.model);
}

}  // namespace
}  // namespace cad2skill::trajectory
