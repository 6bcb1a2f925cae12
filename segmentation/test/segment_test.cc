// The mixture on three well-separated clusters, and the segmentation of analytic pick-and-place
// trajectories with known grasp and release frames.
#include "segmentation/segment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"

namespace cad2skill::segmentation {
namespace {

TEST(Gmm, RecoversThreeWellSeparatedClusters) {
  Rng rng(4);
  const Eigen::Vector3d centres[3] = {{0, 0, 0}, {0.3, 0, 0.1}, {0, 0.4, -0.2}};
  const int counts[3] = {100, 50, 150};
  Eigen::MatrixXd x(300, 3);
  std::vector<int> truth;
  int row = 0;
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < counts[c]; ++i, ++row) {
      x.row(row) = (centres[c] + 0.01 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()))
                       .transpose();
      truth.push_back(c);
    }
  }
  const Gmm g = Gmm::Fit(x, 3, {});
  EXPECT_TRUE(g.converged);
  const auto labels = g.Predict(x);
  // Each true cluster maps to one component, and the means and weights match.
  for (int c = 0; c < 3; ++c) {
    int comp = -1;
    double best = 1e9;
    for (int k = 0; k < 3; ++k) {
      const double d = (g.means[static_cast<std::size_t>(k)] - centres[c]).norm();
      if (d < best) {
        best = d;
        comp = k;
      }
    }
    EXPECT_LT(best, 0.005);
    EXPECT_NEAR(g.weights[static_cast<std::size_t>(comp)], counts[c] / 300.0, 1e-6);
    // Separated clusters: each component is its cluster's sample covariance plus the floor.
    const Eigen::MatrixXd xs = x.middleRows(c == 0 ? 0 : c == 1 ? 100 : 150, counts[c]);
    const Eigen::MatrixXd centred = xs.rowwise() - xs.colwise().mean();
    const Eigen::MatrixXd sample = centred.transpose() * centred / counts[c];
    EXPECT_LT((g.covariances[static_cast<std::size_t>(comp)] - sample -
               1e-6 * Eigen::MatrixXd::Identity(3, 3))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      if (truth[i] == c) {
        EXPECT_EQ(labels[i], comp) << i;
      }
    }
  }
  // Same seed, same fit.
  const Gmm h = Gmm::Fit(x, 3, {});
  EXPECT_EQ(h.means[1], g.means[1]);
  EXPECT_THROW(Gmm::Fit(x.topRows(2), 3, {}), Error);
}

// An object that rests at `a` until `grasp`, is carried to `b` until `release`, then rests; the
// hand comes from `home`, touches `a` at `grasp`, carries, then leaves.
struct Scenario {
  Trajectory hand{"hand", Eigen::MatrixXd::Zero(400, 3), {}};
  std::vector<Trajectory> objects;
};

void AddObject(Scenario& s, const std::string& name, const Eigen::Vector3d& a,
               const Eigen::Vector3d& b, int reach_start, int grasp, int release) {
  Trajectory o{name, Eigen::MatrixXd::Zero(400, 3), {}};
  Rng rng(static_cast<std::uint64_t>(grasp));
  for (int f = 0; f < 400; ++f) {
    Eigen::Vector3d p = b;
    if (f < grasp) {
      p = a;
    } else if (f < release) {
      p = a + (b - a) * double(f - grasp) / (release - grasp);
    }
    p += 0.001 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    o.position.row(f) = p.transpose();
    if (f >= reach_start && f <= release + 20) {
      Eigen::Vector3d h =
          f < grasp     ? a + Eigen::Vector3d(0, 0, 0.3) * double(grasp - f) / (grasp - reach_start)
          : f < release ? p
                        : b + Eigen::Vector3d(0, 0, 0.01 * (f - release));
      s.hand.position.row(f) = h.transpose();
    }
  }
  s.objects.push_back(o);
}

TEST(Segment, TheGraspIsTheEndOfTheHandsStayAtThePiece) {
  // The hand reaches the piece at frame 60 and stays there while the fingers close; the piece
  // leaves with it at frame 72.
  Scenario s;
  s.hand.position.setConstant(1.0);
  s.hand.valid.assign(400, true);
  AddObject(s, "cuboid", {0.0, 0.1, 0.0}, {0.3, 0.1, 0.0}, 30, 72, 130);
  for (int f = 60; f < 72; ++f) s.hand.position.row(f) = Eigen::RowVector3d(0.0, 0.1, 0.0);
  const Segmentation seg = Segment(s.hand, s.objects);
  EXPECT_EQ(seg.objects[0].grasp_nearest, 60);
  EXPECT_NEAR(seg.objects[0].grasp, 72, 1);
  SegmentOptions paper;
  paper.grasp_tolerance_m = 0;  // the nearest frame itself
  paper.hand_stops = false;
  paper.grasp_agree_frames = 0;  // nor the piece's departure
  EXPECT_EQ(Segment(s.hand, s.objects, paper).objects[0].grasp, 60);
}

TEST(Segment, FindsGraspAndReleaseAndOrdersByGrasp) {
  Scenario s;
  s.hand.position.setConstant(1.0);  // far away where not set
  s.hand.valid.assign(400, true);
  for (int f = 0; f < 20; ++f) s.hand.valid[static_cast<std::size_t>(f)] = false;
  AddObject(s, "star", {0.1, 0.0, 0.0}, {0.4, 0.0, 0.0}, 210, 240, 290);
  AddObject(s, "cuboid", {0.0, 0.1, 0.0}, {0.3, 0.1, 0.0}, 30, 60, 120);
  const Segmentation seg = Segment(s.hand, s.objects);
  ASSERT_EQ(seg.objects.size(), 2u);
  EXPECT_EQ(seg.objects[0].name, "cuboid");
  EXPECT_EQ(seg.objects[1].name, "star");
  EXPECT_NEAR(seg.objects[0].grasp, 60, 1);
  EXPECT_NEAR(seg.objects[0].release, 120, 3);
  EXPECT_NEAR(seg.objects[1].grasp, 240, 1);
  EXPECT_NEAR(seg.objects[1].release, 290, 3);
  // The departure: the first frame after the piece's last rest (every position within 3
  // frames within 1 cm; it moves 5 mm a frame from the grasp on).
  for (const auto& o : seg.objects) {
    const int grasp = o.name == "cuboid" ? 60 : 240;
    EXPECT_EQ(o.departure_source, "rest") << o.name;
    EXPECT_GE(o.departure, grasp - 2) << o.name;
    EXPECT_LE(o.departure, grasp + 1) << o.name;
  }
  ASSERT_EQ(seg.sequence.size(), 8u);
  EXPECT_EQ(seg.sequence[0].skill, "reach");
  EXPECT_EQ(seg.sequence[0].start, 20);  // the first frame with a hand
  EXPECT_EQ(seg.sequence[2].skill, "move");
  EXPECT_EQ(seg.sequence[4].object, "star");
  EXPECT_EQ(seg.sequence[4].start, seg.objects[0].release);
  EXPECT_FALSE(seg.objects[0].release_from_hand);
  EXPECT_FALSE(seg.objects[1].release_from_hand);
}

TEST(Segment, OccludedPlacingTakesTheReleaseFromTheHand) {
  Scenario s;
  s.hand.position.setConstant(1.0);
  AddObject(s, "cuboid", {0.0, 0.1, 0.0}, {0.3, 0.1, 0.0}, 30, 60, 120);
  // The hand hides the piece from the end of the lowering until 25 frames after the release: its
  // measured position is the hand's surface, 6 cm off (a tight cluster of its own), so the
  // mixture's post-place component starts only at frame 145.
  for (int f = 108; f < 145; ++f) {
    s.objects[0].position.row(f) = Eigen::RowVector3d(0.3, 0.1, 0.06);
    s.objects[0].position(f, 0) += 1e-4 * (f % 3);
  }
  const Segmentation seg = Segment(s.hand, s.objects);
  ASSERT_EQ(seg.objects.size(), 1u);
  EXPECT_GE(seg.objects[0].release_mixture, 140);
  EXPECT_TRUE(seg.objects[0].release_from_hand);
  EXPECT_NEAR(seg.objects[0].release, 120, 3);
  // With the rule off (a lag no release can exceed) the mixture's frame stands.
  SegmentOptions off;
  off.hand_lag_frames = 1000;
  const Segmentation plain = Segment(s.hand, s.objects, off);
  EXPECT_FALSE(plain.objects[0].release_from_hand);
  EXPECT_EQ(plain.objects[0].release, seg.objects[0].release_mixture);
}

TEST(Segment, AHandThatPassesThePlaceEarlyIsNoArrival) {
  // The hand's track jumps onto the place for two frames (80-81) while the piece it carries is
  // still 20 cm from it: the hand's first frame at the place, but not its arrival there (a piece
  // is released at its place). The mixture's release stands.
  Scenario s;
  s.hand.position.setConstant(1.0);
  AddObject(s, "cuboid", {0.0, 0.1, 0.0}, {0.3, 0.1, 0.0}, 30, 60, 120);
  for (int f = 80; f < 82; ++f) s.hand.position.row(f) = Eigen::RowVector3d(0.3, 0.1, 0.0);
  const ObjectSegmentation o = Segment(s.hand, s.objects).objects[0];
  EXPECT_NE(o.release_source, "hand_arrival");
  EXPECT_NEAR(o.release, 120, 3);
}

// A hand that moves as people do: minimum-jerk moves between waypoints, a pause to close the
// fingers at the piece and one to open them at its place. The piece is carried 8 cm below and
// 3 cm beside the hand point (a rigid grasp), lifted 12 cm and lowered into its place. Truth:
// grasp 85 (the hand leaves the piece), release 160 (the hand stops at the place).
struct Waypoint {
  int frame;
  Eigen::Vector3d hand;
};

Eigen::MatrixXd MinimumJerk(const std::vector<Waypoint>& w, int n) {
  Eigen::MatrixXd out(n, 3);
  for (int f = 0; f < n; ++f) {
    std::size_t k = 0;
    while (k + 1 < w.size() && w[k + 1].frame <= f) ++k;
    if (k + 1 == w.size()) {
      out.row(f) = w[k].hand.transpose();
      continue;
    }
    const double t = double(f - w[k].frame) / (w[k + 1].frame - w[k].frame);
    const double s = t * t * t * (10 - 15 * t + 6 * t * t);
    out.row(f) = (w[k].hand + s * (w[k + 1].hand - w[k].hand)).transpose();
  }
  return out;
}

struct PausedScenario {
  Trajectory hand{"hand", {}, {}};
  Trajectory piece{"star", {}, {}};
};

PausedScenario Paused(bool hover_over_place, bool hide_place) {
  const Eigen::Vector3d grip(0.03, 0.0, 0.08);  // hand point from the piece's centre
  const Eigen::Vector3d a(0.0, 0.0, 0.0), b(0.3, 0.05, 0.0), up(0, 0, 0.12);
  std::vector<Waypoint> w = {{0, a + grip + Eigen::Vector3d(-0.4, 0, 0.3)},
                             {50, a + grip + up},
                             {70, a + grip},  // lowered onto the piece
                             {85, a + grip},  // fingers closed: the grasp
                             {100, a + grip + up}};
  if (hover_over_place) {
    w.push_back({120, b + grip + up});  // carried over the place, stops there,
    w.push_back({140, b + grip + up});
  } else {
    w.push_back({140, b + grip + up});
  }
  w.push_back({160, b + grip});  // lowered: the release
  w.push_back({170, b + grip});  // fingers open
  w.push_back({185, b + grip + up});
  w.push_back({195, b + grip + up});  // a pause above the place
  w.push_back({240, b + grip + Eigen::Vector3d(0.4, 0, 0.3)});
  const int n = 300;
  PausedScenario s;
  s.hand.position = MinimumJerk(w, n);
  s.piece.position.resize(n, 3);
  Rng rng(7);
  for (int f = 0; f < n; ++f) {
    Eigen::Vector3d p = f < 85    ? a
                        : f < 160 ? Eigen::Vector3d(s.hand.position.row(f).transpose() - grip)
                                  : b;
    // The hand hides the placed piece until it has lifted: the piece's box is the hand's.
    if (hide_place && f >= 150 && f < 195) p = s.hand.position.row(f).transpose() - 0.3 * grip;
    s.piece.position.row(f) =
        (p + 0.001 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal())).transpose();
  }
  return s;
}

TEST(Segment, TheHandsStopsMarkGraspAndRelease) {
  for (const bool hover : {false, true}) {
    for (const bool hide : {false, true}) {
      for (const bool first_rest : {false, true}) {
        SCOPED_TRACE(::testing::Message()
                     << "hover " << hover << " hide " << hide << " first rest " << first_rest);
        const PausedScenario s = Paused(hover, hide);
        SegmentOptions options;
        options.place_from_first_rest = first_rest;
        const Segmentation seg = Segment(s.hand, {s.piece}, options);
        const ObjectSegmentation& o = seg.objects[0];
        EXPECT_EQ(o.grasp_source, "hand_stop");
        EXPECT_EQ(o.release_source, "hand_stop");
        EXPECT_NEAR(o.grasp, 85, 2);
        EXPECT_NEAR(o.release, 160, 2);
        // The hover over the place, the hidden place and the pause after the lift are not taken.
        if (hide) {
          EXPECT_GT(o.settle, 180);
        }
        // The place is the piece's, not the box the hiding hand holds still (frames 160-170).
        EXPECT_LT((o.final - Eigen::Vector3d(0.3, 0.05, 0.0)).norm(), 0.01);
        // Without the stops the mixture and the hand's approach rules decide.
        SegmentOptions off = options;
        off.hand_stops = false;
        const ObjectSegmentation plain = Segment(s.hand, {s.piece}, off).objects[0];
        EXPECT_NE(plain.release_source, "hand_stop");
        EXPECT_NE(plain.grasp_source, "hand_stop");
      }
    }
  }
  // Every frame of the first rest counted (place_clear_m 0): the hidden place is the hand's box,
  // 6 cm above the piece, and the release is lost.
  SegmentOptions all;
  all.place_from_first_rest = true;
  all.place_clear_m = 0;
  const PausedScenario hidden = Paused(false, true);
  const ObjectSegmentation o = Segment(hidden.hand, {hidden.piece}, all).objects[0];
  EXPECT_GT((o.final - Eigen::Vector3d(0.3, 0.05, 0.0)).norm(), 0.04);
}

TEST(Segment, ThePlaceIsWhereThePieceFirstRestsAfterThePick) {
  // Placed at b (160), the piece's track moves 8 cm when the hand has long gone (frames 230 on:
  // a neighbour placed beside it pulls its box). With place_from_first_rest (the default) its place
  // is where it first rested after the pick, and the hand's stop at the release matches it; the
  // mean of its last frames is the moved box's.
  PausedScenario s = Paused(false, false);
  const Eigen::RowVector3d b(0.3, 0.05, 0.0), shift(-0.08, 0, 0);
  for (int f = 230; f < 300; ++f) s.piece.position.row(f) = b + shift;
  SegmentOptions on;
  on.place_from_first_rest = true;
  const ObjectSegmentation o = Segment(s.hand, {s.piece}, on).objects[0];
  EXPECT_LT((o.final.transpose() - b).norm(), 0.01);
  EXPECT_EQ(o.release_source, "hand_stop");
  EXPECT_NEAR(o.release, 160, 2);
  EXPECT_NEAR(o.grasp, 85, 2);
  SegmentOptions off;
  off.place_from_first_rest = false;
  const ObjectSegmentation last = Segment(s.hand, {s.piece}, off).objects[0];
  EXPECT_LT((last.final.transpose() - (b + shift)).norm(), 1e-3);
}

TEST(Segment, ALateReleaseFoundWithoutTheStopsDoesNotHideTheNextGrasp) {
  // Two pieces, each picked and placed as in Paused: the cuboid (grasp 85, release 160), then the
  // star (grasp 245, release 310). The cuboid's box reads where it was carried, halfway and 12 cm
  // up, from frame 130 to 270 (a hidden piece's depth), so before the hand's stops its release
  // is found at 270 or later, after the star's grasp, and whichever piece comes second in that
  // release order has its grasp searched between the two late releases, far from the piece: the
  // stops' pass cannot match that piece's stop to its grasp distance. Found again from the grasps
  // between the new releases, both releases are the hand's stops.
  const Eigen::Vector3d grip(0.03, 0.0, 0.08), up(0, 0, 0.12);
  const Eigen::Vector3d a(0.0, 0.0, 0.0), b(0.3, 0.05, 0.0);
  const Eigen::Vector3d c(0.0, 0.25, 0.0), d(0.3, 0.30, 0.0);
  const std::vector<Waypoint> w = {{0, a + grip + Eigen::Vector3d(-0.4, 0, 0.3)},
                                   {50, a + grip + up},
                                   {70, a + grip},
                                   {85, a + grip},
                                   {100, a + grip + up},
                                   {140, b + grip + up},
                                   {160, b + grip},
                                   {170, b + grip},
                                   {185, b + grip + up},
                                   {215, c + grip + up},
                                   {230, c + grip},
                                   {245, c + grip},
                                   {260, c + grip + up},
                                   {290, d + grip + up},
                                   {310, d + grip},
                                   {320, d + grip},
                                   {335, d + grip + up},
                                   {380, d + grip + Eigen::Vector3d(0.4, 0, 0.3)}};
  const int n = 420;
  Trajectory hand{"hand", MinimumJerk(w, n), {}};
  Trajectory cuboid{"cuboid", Eigen::MatrixXd(n, 3), {}}, star{"star", Eigen::MatrixXd(n, 3), {}};
  Rng rng(3);
  const auto noise = [&]() -> Eigen::Vector3d {
    return 0.001 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  };
  for (int f = 0; f < n; ++f) {
    const Eigen::Vector3d held = hand.position.row(f).transpose() - grip;
    Eigen::Vector3d p = f < 85 ? a : f < 160 ? held : b;
    if (f >= 130 && f < 270)
      p = 0.5 * (a + b) + up + 15 * noise();  // the carry's reading, jittering: no rest
    cuboid.position.row(f) = (p + noise()).transpose();
    const Eigen::Vector3d q = f < 245 ? c : f < 310 ? held : d;
    star.position.row(f) = (q + noise()).transpose();
  }
  SegmentOptions once;
  once.release_rounds = 1;
  const Segmentation one = Segment(hand, {cuboid, star}, once);
  const Segmentation rounds = Segment(hand, {cuboid, star});
  ASSERT_EQ(rounds.objects.size(), 2u);
  ASSERT_EQ(rounds.objects[1].name, "star");
  EXPECT_GE(rounds.objects[0].release_mixture, 270);
  const int grasps[] = {85, 245}, releases[] = {160, 310};
  for (int i = 0; i < 2; ++i) {
    const ObjectSegmentation& o = rounds.objects[static_cast<std::size_t>(i)];
    EXPECT_EQ(o.release_source, "hand_stop") << o.name;
    EXPECT_NEAR(o.release, releases[i], 2) << o.name;
    EXPECT_NEAR(o.grasp, grasps[i], 2) << o.name;
    EXPECT_NEAR(o.grasp_distance_m, grip.norm(), 0.01) << o.name;
  }
  // Once only, one of the two grasp searches was narrowed by the other piece's late release.
  EXPECT_TRUE(one.objects[0].release_source != "hand_stop" ||
              one.objects[1].release_source != "hand_stop");
}

TEST(Segment, TheStopAtThePlaceIsSearchedUntilThePieceSettles) {
  // The carried piece's track jumps onto its place for five frames (100-104, as a box read on
  // the hand can), and the mixture's release comes with the jump, 60 frames early. The stop at
  // the place (160) is searched up to the piece's settling (or the next piece's departure),
  // however far that is from the mixture's release: with a search of 5 frames around the
  // mixture's release it is still found.
  PausedScenario s = Paused(false, false);
  for (int f = 100; f < 105; ++f) s.piece.position.row(f) = Eigen::RowVector3d(0.3, 0.05, 0.0);
  SegmentOptions narrow;
  narrow.hand_search_frames = 5;
  const ObjectSegmentation o = Segment(s.hand, {s.piece}, narrow).objects[0];
  EXPECT_LT(o.release_mixture, 110);
  EXPECT_EQ(o.release_source, "hand_stop");
  EXPECT_NEAR(o.release, 160, 2);
}

TEST(Segment, AStopFarFromTheGraspsDistanceIsNotTheRelease) {
  // The hand never pauses at the place: it leaves at once and rests far away. The far rest is a
  // stop, but its distance to the place is nothing like the grasp's; the mixture's rules stand.
  PausedScenario s = Paused(false, false);
  for (int f = 160; f < 300; ++f)
    s.hand.position.row(f) =
        s.hand.position.row(159) + Eigen::RowVector3d(0.02 * (f - 159), 0, 0.01 * (f - 159));
  for (int f = 200; f < 300; ++f) s.hand.position.row(f) = s.hand.position.row(199);
  const ObjectSegmentation o = Segment(s.hand, {s.piece}).objects[0];
  EXPECT_NE(o.release_source, "hand_stop");
  EXPECT_NEAR(o.release, 160, 10);
}

TEST(Segment, WhereTheHandDisagreesThePiecesDepartureIsTheGrasp) {
  // As the octagon behind a box on the right view (docs/imitation.md): the hand that closes on
  // the piece (frames 70-85) hides most of it, so its box shifts 5 cm while it still rests; the
  // hand point jitters by 2 cm there (no stop), swings 5 mm nearer the piece's rest as it lifts
  // (frames 86-90) and pauses above it (100-112). The hand's rules take the end of that pause;
  // the piece's own departure (85) is the grasp.
  PausedScenario s = Paused(false, false);
  const Eigen::Vector3d a(0, 0, 0), grip(0.03, 0.0, 0.08), up(0, 0, 0.12);
  Rng rng(11);
  for (int f = 70; f < 86; ++f) {
    s.hand.position.row(f) =
        (a + grip + 0.02 * Eigen::Vector3d(rng.Uniform() - 0.5, rng.Uniform() - 0.5, 0.5))
            .transpose();
    s.piece.position.row(f) = Eigen::RowVector3d(0.05, 0.0, 0.0);
    s.piece.position(f, 0) += 1e-4 * (f % 3);
  }
  for (int f = 86; f < 91; ++f)  // over the rest, 1.5 cm a frame
    s.hand.position.row(f) = (a + Eigen::Vector3d(0.03 - 0.015 * (f - 86), 0.0, 0.08)).transpose();
  for (int f = 91; f < 100; ++f)
    s.hand.position.row(f) = (a + grip + up * double(f - 90) / 10).transpose();
  for (int f = 100; f < 113; ++f) s.hand.position.row(f) = (a + grip + up).transpose();
  for (int f = 86; f < 113; ++f)
    s.piece.position.row(f) = s.hand.position.row(f) - grip.transpose();
  const ObjectSegmentation o = Segment(s.hand, {s.piece}).objects[0];
  EXPECT_EQ(o.departure_source, "rest");
  EXPECT_NEAR(o.departure, 86, 3);
  EXPECT_EQ(o.grasp_source, "departure");
  EXPECT_EQ(o.grasp, o.departure);
  SegmentOptions hand_only;
  hand_only.grasp_agree_frames = 0;
  const ObjectSegmentation h = Segment(s.hand, {s.piece}, hand_only).objects[0];
  EXPECT_GT(std::abs(h.grasp - 85), 15);
  // A rest radius narrower than the box's shift ends the rest as the hand comes (72), but the
  // track returns to the rest as the hand swings over it (86): that departure is taken back.
  SegmentOptions narrow;
  narrow.rest_radius_m = 0.03;
  const ObjectSegmentation n = Segment(s.hand, {s.piece}, narrow).objects[0];
  EXPECT_EQ(n.departure_source, "mixture");
  EXPECT_GE(n.departure, 86);
}

TEST(Segment, ABoxThatJumpsAwayAndComesBackIsNoDeparture) {
  // As the octagon under the other pieces from the right (docs/imitation.md): while the hand
  // comes down on the piece (frames 60-69) its box jumps 12 cm, beyond the rest radius, then reads
  // back at the rest, jittering by 2.4 cm a frame (no rest), until the lift (85). The rest that
  // ended at 59 is no departure: the piece was back after it. The hand's stop (70-85) is the grasp.
  PausedScenario s = Paused(false, false);
  for (int f = 60; f < 70; ++f) s.piece.position.row(f) = Eigen::RowVector3d(0.12, 0.0, 0.0);
  for (int f = 70; f < 85; ++f)
    s.piece.position.row(f) = Eigen::RowVector3d(f % 2 ? 0.012 : -0.012, 0.0, 0.0);
  const ObjectSegmentation o = Segment(s.hand, {s.piece}).objects[0];
  EXPECT_EQ(o.departure_source, "mixture");
  EXPECT_GE(o.departure, 80);
  EXPECT_EQ(o.grasp_source, "hand_stop");
  EXPECT_NEAR(o.grasp, 85, 2);
}

TEST(Segment, ABlipLongAfterThePlaceIsNotBeforeThePick) {
  // The piece rests at a (frames 0-59), is carried in a line to b (60-119), rests there; from 300
  // to 320 the hand hides it and its box reads 5 cm from where it began (a blip that the
  // mixture puts in the component of the rest before the pick). The release stays at the place.
  Scenario s;
  s.hand.position.setConstant(1.0);
  AddObject(s, "cuboid", {0.0, 0.1, 0.0}, {0.3, 0.1, 0.0}, 30, 60, 120);
  for (int f = 300; f < 320; ++f)
    s.objects[0].position.row(f) = Eigen::RowVector3d(0.05 + 0.001 * (f % 3), 0.1, 0.0);
  const Segmentation seg = Segment(s.hand, s.objects);
  EXPECT_NEAR(seg.objects[0].release, 120, 3);
  EXPECT_NEAR(seg.objects[0].grasp, 60, 3);
  SegmentOptions any;
  any.pick_radius_m = 1e9;  // any frame of the first component counts as before the pick
  const Segmentation old = Segment(s.hand, s.objects, any);
  EXPECT_GT(old.objects[0].release, 300);  // after the blip
}

TEST(Segment, BadInputIsReported) {
  Scenario s;
  AddObject(s, "star", {0.1, 0.0, 0.0}, {0.4, 0.0, 0.0}, 210, 240, 290);
  Trajectory still{"octagon", Eigen::MatrixXd::Constant(400, 3, 0.2), {}};
  for (int f = 0; f < 400; ++f) still.position(f, 0) += 1e-4 * (f % 3);
  EXPECT_THAT(
      [&] {
        Segment(s.hand, {s.objects[0], still});
      },
      ::testing::ThrowsMessage<Error>(::testing::HasSubstr("'octagon' does not move")));
  Trajectory never = s.hand;
  never.valid.assign(400, false);
  EXPECT_THAT([&] { Segment(never, s.objects); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("never seen")));
  Trajectory shorty{"cuboid", Eigen::MatrixXd::Zero(5, 3), {}};
  Trajectory hand5{"hand", Eigen::MatrixXd::Zero(5, 3), {}};
  EXPECT_THAT([&] { Segment(hand5, {shorty}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("too few")));
}

TEST(SegmentOptions, FrameCountsScaleFrom30Fps) {
  const SegmentOptions d;  // 60 and 10 frames at 30 FPS
  EXPECT_EQ(AtFrameRate(d, 15).hand_search_frames, 30);
  EXPECT_EQ(AtFrameRate(d, 15).hand_lag_frames, 5);
  EXPECT_EQ(AtFrameRate(d, 60).hand_lag_frames, 20);
  EXPECT_EQ(AtFrameRate(d, 1).hand_lag_frames, 1);      // at least one frame
  EXPECT_EQ(AtFrameRate(d, 0).hand_search_frames, 60);  // no rate: unchanged
  EXPECT_EQ(AtFrameRate(d, 60).stop_half_window_frames, 6);
  EXPECT_EQ(AtFrameRate(d, 15).stop_after_frames, 8);
}

}  // namespace
}  // namespace cad2skill::segmentation
