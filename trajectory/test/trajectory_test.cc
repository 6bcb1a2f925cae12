// Known answers: back-projection of known points, the window median, the Kalman/RTS smoother on
// a noisy straight line, and tracks with missing detections and missing depth.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "trajectory/kalman.h"
#include "trajectory/tracks.h"

namespace cad2skill::trajectory {
namespace {

CameraIntrinsics Camera() { return {1280, 720, 910.0, 905.0, 641.3, 357.9}; }

TEST(Backprojection, KnownPointsRoundTrip) {
  const CameraIntrinsics cam = Camera();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.1, -0.05, 0.8), Eigen::Vector3d(-0.3, 0.2, 1.5)}) {
    const Eigen::Vector2d px = *cam.Project(p);
    // X = (u - ppx) Z / fx, Y = (v - ppy) Z / fy (the paper's Equation 1, corrected).
    EXPECT_NEAR((px.x() - 641.3) * p.z() / 910.0, p.x(), 1e-12);
    EXPECT_NEAR((px.y() - 357.9) * p.z() / 905.0, p.y(), 1e-12);
    EXPECT_LT((cam.Unproject(px.x(), px.y(), p.z()) - p).norm(), 1e-12);
  }
}

TEST(WindowMedian, IgnoresHolesAndOutliers) {
  Image<float> depth(40, 30, 1, 0.75f);
  Rng rng(2);
  for (int y = 10; y <= 20; ++y)
    for (int x = 15; x <= 25; ++x) {
      const double u = rng.Uniform();
      if (u < 0.3)
        depth.at(x, y) = 0;  // no reading
      else if (u < 0.4)
        depth.at(x, y) = 0.2f;  // a finger in front
      else if (u < 0.42)
        depth.at(x, y) = std::nanf("");  // NaN from a driver
    }
  EXPECT_FLOAT_EQ(WindowMedianDepth(depth, 20, 15, 5), 0.75f);
  Image<float> empty(40, 30, 1, 0.f);
  EXPECT_TRUE(std::isnan(WindowMedianDepth(empty, 20, 15, 5)));
}

TEST(Kalman, SmoothsANoisyStraightLine) {
  Rng rng(9);
  const int n = 90;
  std::vector<double> t;
  Eigen::MatrixXd truth(n, 3), z(n, 3);
  for (int i = 0; i < n; ++i) {
    t.push_back(i / 30.0);
    truth.row(i) = Eigen::RowVector3d(0.1 + 0.2 * t.back(), -0.05 * t.back(), 0.8);
    z.row(i) = truth.row(i) + 0.005 * Eigen::RowVector3d(rng.Normal(), rng.Normal(), rng.Normal());
  }
  const auto rms = [&](const Eigen::MatrixXd& a) {
    return std::sqrt((a - truth).rowwise().squaredNorm().mean() / 3);
  };
  const Eigen::MatrixXd s = SmoothConstantVelocity(t, z, {});
  EXPECT_LT(rms(s), 0.5 * rms(z));  // well below the 5 mm measurement noise
  EXPECT_LT(rms(s), 0.0025);
  // With a third of the rows unmeasured it predicts through them.
  Eigen::MatrixXd gaps = z;
  for (int i = 0; i < n; i += 3) gaps.row(i).setConstant(std::nan(""));
  EXPECT_LT(rms(SmoothConstantVelocity(t, gaps, {})), 0.003);
  EXPECT_THROW(SmoothConstantVelocity(t, Eigen::MatrixXd::Constant(n, 3, std::nan("")), {}), Error);
}

TEST(Tracks, FillsAndFlagsMissingDetectionsAndDepth) {
  const CameraIntrinsics cam = Camera();
  const int n = 12;
  std::vector<double> t;
  std::vector<FrameDetections> dets(n);
  for (int f = 0; f < n; ++f) {
    t.push_back(f / 30.0);
    if (f == 0 || f == 5 || f == 6) continue;  // missed
    detect::Detection d;
    d.class_id = 0;
    d.confidence = 0.9f;
    d.box.center = {600.0 + 10 * f, 300.0};
    d.box.width = 60;
    d.box.height = 40;
    dets[static_cast<std::size_t>(f)].push_back(d);
    detect::Detection weaker = d;  // a second, less confident box of the same class
    weaker.confidence = 0.3f;
    weaker.box.center = {100, 100};
    dets[static_cast<std::size_t>(f)].push_back(weaker);
  }
  // Depth 0.70 m + 1 cm per frame; no valid depth at frame 3.
  const auto depth_of = [&](int f) {
    return Image<float>(1280, 720, 1, f == 3 ? 0.f : static_cast<float>(0.70 + 0.01 * f));
  };
  const auto tracks = BuildTracks({"star"}, dets, depth_of, cam, t, {});
  ASSERT_EQ(tracks.size(), 1u);
  const Track& s = tracks[0];
  EXPECT_EQ(s.detected_frames, 9);
  EXPECT_EQ(s.depth_frames, 8);
  EXPECT_EQ(s.fill[0], Fill::kBackfilled);
  EXPECT_EQ(s.fill[1], Fill::kMeasured);
  EXPECT_EQ(s.fill[3], Fill::kDepthInterpolated);
  EXPECT_EQ(s.fill[5], Fill::kCarriedForward);
  EXPECT_EQ(s.fill[6], Fill::kCarriedForward);
  // Measured: the best box's centre back-projected at its depth.
  EXPECT_LT((s.filled.row(2).transpose() - cam.Unproject(620, 300, 0.72)).norm(), 1e-6);
  // Interpolated depth at frame 3 between frames 2 and 4.
  EXPECT_NEAR(s.filled(3, 2), 0.73, 1e-6);
  EXPECT_EQ(s.filled.row(5), s.filled.row(4));
  EXPECT_EQ(s.filled.row(0), s.filled.row(1));
  EXPECT_TRUE(s.smoothed.allFinite());
  EXPECT_THAT(TrackCsv(s, t), ::testing::HasSubstr("depth_interpolated"));
  // Errors name the class.
  EXPECT_THAT(
      [&] {
        BuildTracks({"star", "hand"}, dets, depth_of, cam, t, {});
      },
      ::testing::ThrowsMessage<Error>(::testing::HasSubstr("'hand' is never detected")));
  const auto no_depth = [](int) { return Image<float>(1280, 720, 1, 0.f); };
  EXPECT_THAT([&] { BuildTracks({"star"}, dets, no_depth, cam, t, {}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("never with valid depth")));
  // Dropping: a seeded fraction.
  int before = 0, after = 0;
  const auto dropped = DropDetections(dets, 0.5, 3);
  for (int f = 0; f < n; ++f) {
    before += static_cast<int>(dets[static_cast<std::size_t>(f)].size());
    after += static_cast<int>(dropped[static_cast<std::size_t>(f)].size());
  }
  EXPECT_LT(after, before);
  EXPECT_GT(after, 0);
}

}  // namespace
}  // namespace cad2skill::trajectory
