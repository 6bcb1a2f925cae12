// Known answers: back-projection of known points, the window median, the Kalman/RTS smoother on
// a noisy straight line, and tracks with missing detections and missing depth.
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "trajectory/kalman.h"
#include "trajectory/table_plane.h"
#include "trajectory/tracks.h"

namespace cad2skill::trajectory {
namespace {

CameraIntrinsics Camera() { return {1280, 720, 910.0, 905.0, 641.3, 357.9}; }

// A detection of class 0 at 0.9, its box w x h px centred at (u, v).
detect::Detection Piece(double u, double v, double w = 30, double h = 30) {
  detect::Detection d;
  d.class_id = 0;
  d.confidence = 0.9f;
  d.box.center = {u, v};
  d.box.width = w;
  d.box.height = h;
  return d;
}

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
    const detect::Detection d = Piece(600.0 + 10 * f, 300.0, 60, 40);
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

// A piece rests on the table (its depth the static scene's), is lifted 20 cm and carried fast;
// in four frames of the carry its readings are lost and the window sees the table behind it.
// Those four are refused (interpolated between the carry's own depths); at rest, before and
// after, the static scene's depth is the piece's and is kept.
TEST(Tracks, RefusesTheStaticSceneBehindAMovingBox) {
  const CameraIntrinsics cam = Camera();
  const int n = 16;
  std::vector<double> t;
  std::vector<FrameDetections> dets(n);
  std::vector<double> u(n);
  for (int f = 0; f < n; ++f) {
    t.push_back(f / 30.0);
    u[f] = f < 3 ? 400 : (f < 12 ? 400 + 25.0 * (f - 2) : 625);
    dets[static_cast<std::size_t>(f)].push_back(Piece(u[f], 300.0));
  }
  const Image<float> table(1280, 720, 1, 0.86f);
  const auto depth_of = [&](int f) {
    const bool lifted = f >= 3 && f < 12, lost = f >= 5 && f <= 8;
    return Image<float>(1280, 720, 1, lifted && !lost ? 0.66f : 0.86f);
  };
  const auto without = BuildTracks({"star"}, dets, depth_of, cam, t, {});
  EXPECT_NEAR(without[0].filled(6, 2), 0.86, 1e-6);  // the table, 20 cm behind the piece
  const auto with = BuildTracks({"star"}, dets, depth_of, cam, t, {}, {}, {}, table);
  const Track& s = with[0];
  EXPECT_EQ(s.background_frames, 4);
  for (int f = 5; f <= 8; ++f) {
    EXPECT_EQ(s.fill[static_cast<std::size_t>(f)], Fill::kDepthInterpolated) << f;
    EXPECT_NEAR(s.filled(f, 2), 0.66, 1e-6) << f;
  }
  EXPECT_EQ(s.fill[0], Fill::kMeasured);  // at rest on the table: the table's depth is its own
  EXPECT_NEAR(s.filled(1, 2), 0.86, 1e-6);
  EXPECT_NEAR(s.filled(14, 2), 0.86, 1e-6);  // placed, at rest again
}

// A box that travels 30 px (2.6 cm) a frame, turns sharply at frame 20 and comes back; its
// centre jumps 300 px for frame 10 (a foreground centroid that takes another blob for a frame)
// and its depth 20 cm for frames 30 and 31. The three are refused and carried forward; every
// sample of the motion, the turnaround included, is kept; with the rule off all are measured.
TEST(Tracks, RefusesOneOffJumpsAndKeepsSteadyMotion) {
  const CameraIntrinsics cam = Camera();
  const int n = 40;
  std::vector<double> t;
  std::vector<FrameDetections> dets(n);
  for (int f = 0; f < n; ++f) {
    t.push_back(f / 30.0);
    dets[static_cast<std::size_t>(f)].push_back(
        Piece(300.0 + 30.0 * (f <= 20 ? f : 40 - f) + (f == 10 ? 300 : 0), 300.0));
  }
  const auto depth_of = [](int f) {
    return Image<float>(1280, 720, 1, f == 30 || f == 31 ? 1.0f : 0.8f);
  };
  const Track s = BuildTracks({"hand"}, dets, depth_of, cam, t, {})[0];
  EXPECT_EQ(s.outlier_frames, 3);
  for (int f = 0; f < n; ++f) {
    const bool jump = f == 10 || f == 30 || f == 31;
    EXPECT_EQ(s.fill[static_cast<std::size_t>(f)], jump ? Fill::kOutlier : Fill::kMeasured) << f;
  }
  EXPECT_EQ(s.filled.row(10), s.filled.row(9));
  EXPECT_EQ(s.filled.row(31), s.filled.row(29));
  EXPECT_LT((s.filled.row(20).transpose() - cam.Unproject(900, 300, 0.8)).norm(), 1e-6);
  EXPECT_THAT(TrackCsv(s, t), ::testing::HasSubstr(",outlier"));
  TrackOptions off;
  off.outlier_radius_m = 0;
  const Track all = BuildTracks({"hand"}, dets, depth_of, cam, t, off)[0];
  EXPECT_EQ(all.outlier_frames, 0);
  EXPECT_NEAR(all.filled(30, 2), 1.0, 1e-6);
  // Fewer than three samples in a window are not judged: sparse detections keep theirs.
  Eigen::MatrixXd sparse = Eigen::MatrixXd::Constant(9, 3, std::nan(""));
  sparse.row(0) << 0, 0, 1;
  sparse.row(2) << 0.5, 0, 1;
  sparse.row(6) << 0, 0, 2;
  sparse.row(8) << 0, 0, 1;
  EXPECT_TRUE(OneOffJumps(sparse, 0.05, 2).empty());
  // Beside the gaps, within a reach of 6 frames: the nearest two samples on each side judge them
  // (frame 2 against 0, 6 and 8; frame 6 against 0, 2 and 8); within 3 each has one neighbour.
  EXPECT_EQ(OneOffJumps(sparse, 0.05, 2, 6), (std::vector<int>{2, 6}));
  EXPECT_TRUE(OneOffJumps(sparse, 0.05, 2, 3).empty());
  sparse.row(4) << 0, 0, 1;  // frames 2, 4, 6 in one window: 2 and 6 are the jumps
  EXPECT_EQ(OneOffJumps(sparse, 0.05, 2), (std::vector<int>{2, 6}));
}

// A piece at rest whose box, as the hand covers it, is missed for a frame, taken once from
// something else, then missed for 14 frames: that one box is refused (beside the gaps its own
// window has two samples) and the rest carried through the gap; without the reach it is measured
// and carried forward through the whole gap.
TEST(Tracks, RefusesAJumpBesideAGap) {
  const CameraIntrinsics cam = Camera();
  const int n = 40;
  std::vector<double> t;
  std::vector<FrameDetections> dets(n);
  for (int f = 0; f < n; ++f) {
    t.push_back(f / 30.0);
    if (f == 19 || (f > 20 && f < 35)) continue;
    dets[static_cast<std::size_t>(f)].push_back(f == 20 ? Piece(900, 500)
                                                        : Piece(300 + (f >= 35 ? 5 : 0), 300));
  }
  const auto depth_of = [](int) { return Image<float>(1280, 720, 1, 0.8f); };
  const Track s = BuildTracks({"octagon"}, dets, depth_of, cam, t, {})[0];
  EXPECT_EQ(s.outlier_frames, 1);
  EXPECT_EQ(s.fill[20], Fill::kOutlier);
  EXPECT_EQ(s.fill[25], Fill::kCarriedForward);
  EXPECT_EQ(s.filled.row(25), s.filled.row(18));
  TrackOptions near;
  near.outlier_reach_frames = 2;  // the half window: no reach
  const Track kept = BuildTracks({"octagon"}, dets, depth_of, cam, t, near)[0];
  EXPECT_EQ(kept.outlier_frames, 0);
  EXPECT_EQ(kept.fill[20], Fill::kMeasured);
  EXPECT_EQ(kept.filled.row(25), kept.filled.row(20));
}

TEST(FillGaps, CarriesForwardAndBackfillsKnownRows) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd p(6, 3);
  p << nan, nan, nan,  //
      1, 2, 3,         //
      nan, nan, nan,   //
      4, 5, 6,         //
      7, nan, 9,       // one value missing: the row is missing
      nan, nan, nan;
  std::vector<Fill> fill;
  FillGaps(p, fill);
  Eigen::MatrixXd want(6, 3);
  want << 1, 2, 3, 1, 2, 3, 1, 2, 3, 4, 5, 6, 4, 5, 6, 4, 5, 6;
  EXPECT_EQ(p, want);
  EXPECT_EQ(fill,
            (std::vector<Fill>{Fill::kBackfilled, Fill::kMeasured, Fill::kCarriedForward,
                               Fill::kMeasured, Fill::kCarriedForward, Fill::kCarriedForward}));
  Eigen::MatrixXd none = Eigen::MatrixXd::Constant(3, 3, nan);
  EXPECT_THAT([&] { FillGaps(none, fill); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("none of the 3 rows")));
}

class CsvFile : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& text) {
    const auto p =
        std::filesystem::temp_directory_path() /
        ("cad2skill_csv_" + std::to_string(::getpid()) + "_" + std::to_string(n_++) + ".csv");
    std::ofstream(p) << text;
    files_.push_back(p);
    return p;
  }
  void TearDown() override {
    for (const auto& f : files_) std::filesystem::remove(f);
  }
  std::vector<std::filesystem::path> files_;
  int n_ = 0;
};

TEST_F(CsvFile, MissedFramesAreNaNWhenAllowedAndRawColumnsArePreferred) {
  const auto f = Write("frame,time_s,x,y,z\n0,0,1,2,3\n1,0.5,nan,nan,nan\n2,1,,,\n3,1.5,4,5,6\n");
  EXPECT_THAT([&] { ReadTrajectoryCsv(f); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr(":3: 'x' is not a number")));
  CsvReadOptions o;
  o.allow_missing = true;
  const auto c = ReadTrajectoryCsv(f, o);
  ASSERT_EQ(c.position.rows(), 4);
  EXPECT_EQ(c.missing_rows, 2);
  EXPECT_EQ(c.first_missing_line, 3);
  EXPECT_TRUE(std::isnan(c.position(1, 0)) && std::isnan(c.position(2, 2)));
  EXPECT_EQ(c.position(3, 1), 5);
  const auto partial = Write("time_s,x,y,z\n0,1,2,3\n1,1,nan,3\n");
  EXPECT_THAT([&] { ReadTrajectoryCsv(partial, o); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr(":3: x, y, z: some are")));
  const auto back = Write("time_s,x,y,z\n0,1,2,3\n0,1,2,3\n");
  EXPECT_THAT([&] { ReadTrajectoryCsv(back, o); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("time_s does not increase")));
  // TrackCsv's columns: the positions before smoothing and the fill flags.
  const auto track = Write(
      "frame,time_s,x,y,z,raw_x,raw_y,raw_z,u,v,depth,fill\n"
      "0,0,9,9,9,1,2,3,,,,backfilled\n1,0.1,9,9,9,1,2,3,5,5,0.7,measured\n");
  o.prefer_raw = true;
  const auto r = ReadTrajectoryCsv(track, o);
  EXPECT_TRUE(r.raw);
  EXPECT_EQ(r.position(0, 2), 3);
  EXPECT_EQ(r.fill, (std::vector<Fill>{Fill::kBackfilled, Fill::kMeasured}));
  const auto bad_fill = Write("time_s,x,y,z,raw_x,raw_y,raw_z,fill\n0,1,2,3,1,2,3,guessed\n");
  EXPECT_THAT([&] { ReadTrajectoryCsv(bad_fill, o); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr(":2: 'fill' is 'guessed'")));
}

// A table 0.8 m below a camera tilted 35 degrees down, two boxes on it, sensor noise and
// dropouts: the plane's normal (to the camera) and distance.
TEST(TablePlane, FitsAKnownPlaneUnderBoxesNoiseAndHoles) {
  CameraIntrinsics cam;
  cam.width = 320;
  cam.height = 240;
  cam.fx = cam.fy = 300;
  cam.cx = 160;
  cam.cy = 120;
  const double tilt = 35 * M_PI / 180;
  // Camera frame: the table's normal toward the camera, n . p = -d on the table.
  const Eigen::Vector3d n(0, -std::cos(tilt), -std::sin(tilt));
  const double d = 0.8;
  Rng rng(4);
  Image<float> depth(320, 240, 1, 0.f);
  for (int v = 0; v < 240; ++v)
    for (int u = 0; u < 320; ++u) {
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1);
      const double denom = n.dot(ray);
      if (denom >= 0) continue;  // above the horizon
      double z = -d / denom;
      const bool box = (u > 60 && u < 120 && v > 150 && v < 200) || (u > 200 && u < 260 && v > 140);
      if (box) z -= 0.06;                 // a box's top, 6 cm nearer
      if (rng.Uniform() < 0.1) continue;  // dropouts
      depth.at(u, v) = static_cast<float>(z + rng.Normal(0, 0.002 * z * z));
    }
  const TablePlane t = FitTablePlane(depth, cam, {}, "synthetic");
  EXPECT_GT(t.normal.dot(n), std::cos(0.5 * M_PI / 180)) << t.normal.transpose();
  EXPECT_NEAR(t.distance_m, d, 0.003);
  EXPECT_GT(t.inliers, 0.6 * t.points);
  // Same input and seed: the same plane.
  EXPECT_EQ(FitTablePlane(depth, cam, {}, "synthetic").normal, t.normal);
  // The median of frames keeps a pixel that half of them see; no depth at all is an error.
  Image<float> hole(320, 240, 1, 0.f);
  const Image<float> med = MedianDepth({depth, depth, hole});
  EXPECT_EQ(med.at(160, 200), depth.at(160, 200));
  EXPECT_EQ(MedianDepth({depth, hole, hole}).at(160, 200), 0.f);
  EXPECT_THAT(
      [&] { FitTablePlane(hole, cam, {}, "rec.bag"); },
      ::testing::ThrowsMessage<Error>(::testing::HasSubstr("rec.bag: 0 pixel(s) with depth")));
  // Depth that is no plane (random): refused, naming the share.
  Image<float> noise(320, 240, 1, 0.f);
  for (int v = 0; v < 240; ++v)
    for (int u = 0; u < 320; ++u) noise.at(u, v) = static_cast<float>(rng.Uniform(0.5, 3.0));
  EXPECT_THAT([&] { FitTablePlane(noise, cam, {}, "rec.bag"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("no table plane")));
}

}  // namespace
}  // namespace cad2skill::trajectory
