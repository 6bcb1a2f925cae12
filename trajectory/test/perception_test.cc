// Known answers for the demonstration's perception: the foreground of a synthetic RGB-D
// sequence with an arm of known shape (depth dropouts, a shadow, a piece that moves), the far end
// and hand point of a known region, the tracker's errors, and gating through a gap and against a
// distractor.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "trajectory/foreground.h"
#include "trajectory/gating.h"

namespace cad2skill::trajectory {
namespace {

constexpr int kW = 320, kH = 240;
CameraIntrinsics Camera() { return {kW, kH, 300.0, 300.0, 160.0, 120.0}; }

struct Scene {
  bool arm = false;
  double arm_x = 160, tip_y = 100;  // a vertical arm 20 px wide from the bottom edge up to tip_y
  bool piece_moved = false;         // a 20 x 20 px piece: at (60, 60) before, at (250, 60) after
  double camera_shift_m = 0;        // the whole table nearer (a moved camera)
};

bool InArm(const Scene& s, int x, int y) {
  return s.arm && std::abs(x - s.arm_x) <= 10 && y >= s.tip_y;
}

RgbdFrame Render(const Scene& s, std::uint64_t seed) {
  Rng rng(seed);
  RgbdFrame f{Image<std::uint8_t>(kW, kH, 3), Image<float>(kW, kH, 1)};
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      double z = 1.0 - s.camera_shift_m;
      std::array<double, 3> c = {120, 110, 100};
      const int px = s.piece_moved ? 250 : 60;
      if (std::abs(x - px) <= 10 && std::abs(y - 60) <= 10) {
        z -= 0.03;
        c = {200, 40, 30};
      }
      // The arm's shadow on the table, to its right: darker, same chromaticity, depth valid.
      if (s.arm && x > s.arm_x + 10 && x <= s.arm_x + 30 && y >= s.tip_y) {
        for (auto& v : c) v *= 0.6;
      }
      bool valid = true;
      if (InArm(s, x, y)) {
        z = 0.85;
        c = {90, 140, 210};           // a sleeve: nothing like skin
        valid = rng.Uniform() > 0.4;  // motion and edge dropouts
      }
      z += 0.002 * rng.Normal();
      f.depth_m.at(x, y) = valid ? static_cast<float>(z) : 0.f;
      for (int k = 0; k < 3; ++k)
        f.rgb.at(x, y, k) = static_cast<std::uint8_t>(
            std::clamp(c[static_cast<std::size_t>(k)] + 3 * rng.Normal(), 0.0, 255.0));
    }
  return f;
}

TEST(Foreground, ArmOfKnownShapeDespiteDropoutsAndShadow) {
  std::vector<RgbdFrame> still;
  for (int i = 0; i < 8; ++i) still.push_back(Render(Scene{}, 100 + i));
  const StaticScene model = BuildStaticScene(still);
  EXPECT_NEAR(model.depth_m.at(5, 5), 1.0, 0.003);
  EXPECT_NEAR(model.sigma_m.at(5, 5), 0.002, 0.0015);
  Scene s;
  s.arm = true;
  const ForegroundOptions o;
  const Image<std::uint8_t> mask = ForegroundMask(Render(s, 7), {&model}, o);
  int arm_px = 0, arm_fg = 0, other_fg = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool fg = mask.at(x, y) != 0;
      if (InArm(s, x, y)) {
        ++arm_px;
        arm_fg += fg;
      } else {
        other_fg += fg;
      }
    }
  EXPECT_GT(arm_fg, 0.97 * arm_px);    // dropouts filled from colour and closing
  EXPECT_LT(other_fg, 0.03 * arm_px);  // not the shadow, not the static piece
}

TEST(Foreground, FarEndAndHandPointOfAKnownRegion) {
  // A 21 px wide bar from the bottom edge up to row 60, at 0.8 m: the far end is the bar's top,
  // the hand the bar's top fx * 0.2 / 0.8 = 75 px, its centroid that far / 2 below the top.
  Image<std::uint8_t> mask(kW, kH, 1, 0);
  Image<float> depth(kW, kH, 1, 0.f);
  for (int y = 60; y < kH; ++y)
    for (int x = 150; x <= 170; ++x) {
      mask.at(x, y) = 255;
      depth.at(x, y) = 0.8f;
    }
  // A blob that does not touch the border is not an arm, however large.
  for (int y = 20; y < 50; ++y)
    for (int x = 20; x < 100; ++x) mask.at(x, y) = 255;
  const ArmRegion a = FindArm(mask, depth, Camera(), ForegroundOptions{});
  ASSERT_TRUE(a.found);
  EXPECT_EQ(a.area_px, 21 * (kH - 60));
  EXPECT_NEAR(a.entry.x(), 160, 0.5);
  EXPECT_GT(a.entry.y(), kH - 4);
  EXPECT_NEAR(a.far_end.x(), 160, 3);
  EXPECT_NEAR(a.far_end.y(), 60, 1.5);
  EXPECT_NEAR(a.hand.x(), 160, 0.5);
  EXPECT_NEAR(a.hand.y(), 60 + 75.0 / 2, 2.0);
  EXPECT_NEAR(a.hand_depth_m, 0.8 + ForegroundOptions{}.hand_depth_offset_m, 1e-6);
  EXPECT_NEAR(std::max(a.hand_box.width, a.hand_box.height), 75, 3);
  // Nothing at the border: no arm.
  Image<std::uint8_t> none(kW, kH, 1, 0);
  EXPECT_FALSE(FindArm(none, depth, Camera(), ForegroundOptions{}).found);
}

// 10 frames without the hand, the arm reaching in and out over 20, a piece moved meanwhile,
// 10 frames without the hand at the end.
Scene SequenceFrame(int f) {
  Scene s;
  if (f >= 10 && f < 30) {
    s.arm = true;
    s.tip_y = 200 - 6.0 * std::min(f - 10, 29 - f);  // up to row 146 and back
    s.arm_x = 100 + 5.0 * (f - 10);
  }
  s.piece_moved = f >= 20;
  return s;
}

TEST(Foreground, TracksTheArmThroughASequence) {
  ForegroundOptions o;
  o.background_s = 10.0 / 30;  // 10 frames at 30 FPS
  const auto frame = [](int f) { return Render(SequenceFrame(f), 1000 + f); };
  const ForegroundHandTrack t = TrackHandByForeground(40, 30, frame, Camera(), o, {}, "seq");
  EXPECT_EQ(t.start_background_frames, 10);
  EXPECT_EQ(t.end_background_frames, 10);
  EXPECT_EQ(t.first_arm_frame, 10);
  EXPECT_EQ(t.last_arm_frame, 29);
  EXPECT_EQ(t.arm_frames, 20);
  for (int f = 10; f < 30; ++f) {
    const Scene s = SequenceFrame(f);
    const ArmRegion& a = t.frames[static_cast<std::size_t>(f)];
    ASSERT_TRUE(a.found) << f;
    EXPECT_NEAR(a.far_end.x(), s.arm_x, 3) << f;
    EXPECT_NEAR(a.far_end.y(), s.tip_y, 2) << f;
    EXPECT_NEAR(a.hand_depth_m, 0.85 + o.hand_depth_offset_m, 0.01) << f;
  }
}

// A piece's box lies over the arm's last 20 px in every frame (a false detection on the fingers,
// or a piece they cover while they release it). By default the box does not cut the arm: the far
// end stays at the tip. With the boxes cleared (ignore_piece_boxes) the far end and the hand point
// move back along the arm by about the box's size.
TEST(Foreground, APieceBoxOverTheFingersDoesNotCutTheHand) {
  const auto frame = [](int f) { return Render(SequenceFrame(f), 1000 + f); };
  const auto box_on_tip = [](int f) {
    const Scene s = SequenceFrame(f);
    OrientedBox b;
    b.center = {s.arm_x, s.tip_y + 10};
    b.width = 24;
    b.height = 20;
    return s.arm ? std::vector<OrientedBox>{b} : std::vector<OrientedBox>{};
  };
  ForegroundOptions o;
  o.background_s = 10.0 / 30;
  EXPECT_FALSE(o.ignore_piece_boxes);
  const ForegroundHandTrack kept =
      TrackHandByForeground(40, 30, frame, Camera(), o, box_on_tip, "seq");
  o.ignore_piece_boxes = true;
  const ForegroundHandTrack cut =
      TrackHandByForeground(40, 30, frame, Camera(), o, box_on_tip, "seq");
  for (int f = 12; f < 28; ++f) {
    const Scene s = SequenceFrame(f);
    const ArmRegion& a = kept.frames[static_cast<std::size_t>(f)];
    const ArmRegion& c = cut.frames[static_cast<std::size_t>(f)];
    ASSERT_TRUE(a.found && c.found) << f;
    EXPECT_NEAR(a.far_end.y(), s.tip_y, 2) << f;
    EXPECT_GT(c.far_end.y(), s.tip_y + 15) << f;
    EXPECT_GT(c.hand.y(), a.hand.y() + 10) << f;
  }
}

TEST(Foreground, ErrorsNameWhatIsMissing) {
  ForegroundOptions o;
  o.background_s = 10.0 / 30;
  // The arm already moving in the first frames.
  const auto early = [](int f) {
    Scene s;
    s.arm = true;
    s.tip_y = 150 + 3 * f;
    return Render(s, 2000 + f);
  };
  EXPECT_THAT([&] { TrackHandByForeground(40, 30, early, Camera(), o, {}, "rec"); },
              testing::ThrowsMessage<Error>(
                  testing::HasSubstr("the recording must start without the hand in view")));
  // An arm that enters and leaves inside the first frames.
  const auto quick = [](int f) {
    Scene s;
    s.arm = f >= 3 && f < 6;
    return Render(s, 2500 + f);
  };
  EXPECT_THAT([&] { TrackHandByForeground(40, 30, quick, Camera(), o, {}, "rec"); },
              testing::ThrowsMessage<Error>(testing::HasSubstr(
                  "rec: frame 3: something enters the view during the first 10 frames")));
  // Nothing ever enters.
  const auto empty = [](int f) { return Render(Scene{}, 3000 + f); };
  EXPECT_THAT(
      [&] { TrackHandByForeground(40, 30, empty, Camera(), o, {}, "rec"); },
      testing::ThrowsMessage<Error>(testing::HasSubstr("rec: no arm ever enters the view")));
  // The camera moved between the start and the end.
  const auto moved = [](int f) {
    Scene s = SequenceFrame(f);
    if (f >= 30) s.camera_shift_m = 0.05;
    return Render(s, 4000 + f);
  };
  EXPECT_THAT([&] { TrackHandByForeground(40, 30, moved, Camera(), o, {}, "rec"); },
              testing::ThrowsMessage<Error>(testing::HasSubstr("the camera moved")));
}

detect::Detection Det(double x, double y, float conf, int cls = 0) {
  detect::Detection d;
  d.box.center = {x, y};
  d.box.width = 20;
  d.box.height = 10;
  d.class_id = cls;
  d.confidence = conf;
  return d;
}

TEST(Gating, KeepsATrackThroughAGapAndRejectsADistractor) {
  // A piece moving 2 px per frame to the right; frames 20-29 without any detection, then weak
  // ones (0.08, below the start threshold but above the floor); a same-class distractor with
  // high confidence far away in frames 35-45. The first three frames have only weak detections:
  // the track, started at frame 3, runs back over them.
  std::vector<FrameDetections> dets(60);
  for (int f = 0; f < 60; ++f) {
    const double x = 50 + 2.0 * f;
    if (f >= 3 && f < 20) dets[static_cast<std::size_t>(f)].push_back(Det(x, 100, 0.9f));
    if (f < 3) dets[static_cast<std::size_t>(f)].push_back(Det(x, 100, 0.1f));  // weak, before
    if (f >= 30) dets[static_cast<std::size_t>(f)].push_back(Det(x, 100, 0.08f));
    if (f >= 35 && f <= 45) dets[static_cast<std::size_t>(f)].push_back(Det(280, 200, 0.95f));
    dets[static_cast<std::size_t>(f)].push_back(Det(30, 30, 0.02f));  // below the floor
  }
  GateStats stats;
  const auto kept = GateDetections(dets, 1, 320, GateOptions{}, &stats);
  for (int f = 0; f < 60; ++f) {
    const auto& k = kept[static_cast<std::size_t>(f)];
    if (f >= 20 && f < 30) {
      EXPECT_TRUE(k.empty()) << f;
      continue;
    }
    ASSERT_EQ(k.size(), 1u) << f;
    EXPECT_NEAR(k[0].box.center.x(), 50 + 2.0 * f, 1e-9) << f;  // never the distractor
  }
  EXPECT_EQ(stats.tracked[0], 50);
  EXPECT_EQ(stats.rejected[0], 0);  // the distractor came with the true piece inside the gate
  EXPECT_EQ(stats.restarts[0], 0);
  // Without the per-frame best rule's help: the distractor alone, beside nothing, is rejected
  // while the track is young and taken once the track has been lost for max_gap_frames.
  std::vector<FrameDetections> alone(80);
  for (int f = 0; f < 10; ++f) alone[static_cast<std::size_t>(f)].push_back(Det(50, 100, 0.9f));
  for (int f = 15; f < 80; ++f) alone[static_cast<std::size_t>(f)].push_back(Det(280, 200, 0.9f));
  const auto k2 = GateDetections(alone, 1, 320, GateOptions{}, &stats);
  EXPECT_TRUE(k2[15].empty());
  EXPECT_TRUE(k2[38].empty());
  EXPECT_EQ(k2[40].size(), 1u);  // the gap since frame 9 exceeds 30 frames
  EXPECT_EQ(stats.restarts[0], 1);
  EXPECT_GT(stats.rejected[0], 20);
}

OrientedBox HandAt(double x, double y, double w = 20, double h = 20) {
  OrientedBox b;
  b.center = {x, y};
  b.width = w;
  b.height = h;
  return b;
}

TEST(Gating, TheHandRuleFollowsACarriedPieceAndRefusesAFalseOne) {
  // A piece rests at (50, 100) in frames 0-15; the hand (a 20 px box) comes down to it by frame
  // 15, carries it (hidden: no detection) along y = 100 to x = 250 by frame 40 and leaves
  // upwards; the piece is seen again at (250, 100) from frame 42. A same-class false detection,
  // more confident, sits at (150, 250) from frame 25 on, off the hand's path. The image is 320
  // wide: reach 0.04 * 320 = 12.8 px beyond the hand's box.
  const int n = 80;
  std::vector<FrameDetections> dets(n);
  std::vector<std::optional<OrientedBox>> hand(n);
  for (int f = 0; f < n; ++f) {
    auto& d = dets[static_cast<std::size_t>(f)];
    if (f < 16) d.push_back(Det(50, 100, 0.9f));
    if (f >= 42) d.push_back(Det(250, 100, 0.9f));
    if (f >= 25) d.push_back(Det(150, 250, 0.95f));
    auto& h = hand[static_cast<std::size_t>(f)];
    if (f >= 10 && f < 15) h = HandAt(50, 40 + 12.0 * (f - 10));
    if (f >= 15 && f <= 40) h = HandAt(50 + 8.0 * (f - 15), 100);
    if (f > 40 && f < 60) h = HandAt(250, 100 - 4.0 * (f - 40));
  }
  GateStats stats;
  const auto kept = GateDetections(dets, 1, 320, GateOptions{}, &stats, &hand, -1);
  for (int f = 0; f < n; ++f) {
    const auto& k = kept[static_cast<std::size_t>(f)];
    if (f >= 16 && f < 42) {
      EXPECT_TRUE(k.empty()) << f;  // hidden; the false detection is never taken
      continue;
    }
    ASSERT_EQ(k.size(), 1u) << f;
    EXPECT_NEAR(k[0].box.center.x(), f < 16 ? 50 : 250, 1e-9) << f;
  }
  EXPECT_EQ(stats.restarts[0], 1);  // re-found at the release, 26 frames after it was hidden
  EXPECT_GT(stats.hand_rejected[0], 10);
  // Without the hand rule the false detection takes the track once the gap exceeds 30 frames.
  GateOptions off;
  off.hand_rule = false;  // (the rule needs hand boxes; without them it is off anyway)
  const auto plain = GateDetections(dets, 1, 320, off, &stats, &hand, -1);
  EXPECT_TRUE(plain[42].empty());  // 26 frames: not yet lost for long
  ASSERT_EQ(plain[50].size(), 1u);
  EXPECT_EQ(plain[50][0].box.center.x(), 150);
  // A hand that never comes near the resting piece cannot have moved it: a confident detection
  // of its class elsewhere, even where the hand is, is refused.
  std::vector<FrameDetections> rest(n);
  std::vector<std::optional<OrientedBox>> away(n);
  for (int f = 0; f < n; ++f) {
    if (f < 20) rest[static_cast<std::size_t>(f)].push_back(Det(50, 100, 0.9f));
    if (f >= 30) rest[static_cast<std::size_t>(f)].push_back(Det(250, 100, 0.9f));
    if (f >= 20) away[static_cast<std::size_t>(f)] = HandAt(250, 100);
  }
  const auto refused = GateDetections(rest, 1, 320, GateOptions{}, &stats, &away, -1);
  for (int f = 20; f < n; ++f) EXPECT_TRUE(refused[static_cast<std::size_t>(f)].empty()) << f;
  EXPECT_EQ(stats.restarts[0], 0);
  // The hand's own class is gated without the rule.
  const auto own = GateDetections(rest, 1, 320, GateOptions{}, &stats, &away, 0);
  EXPECT_TRUE(own[40].empty());
  EXPECT_EQ(own[55].size(), 1u);  // restarted after max_gap_frames
  // A weak false detection keeping the track at the old place while the piece is carried: the
  // hand came to the track (frame 15), so the release is still where the hand has been.
  auto stuck = dets;
  for (int f = 16; f < 45; ++f) stuck[static_cast<std::size_t>(f)].push_back(Det(52, 100, 0.06f));
  const auto followed = GateDetections(stuck, 1, 320, GateOptions{}, &stats, &hand, -1);
  ASSERT_EQ(followed[50].size(), 1u);
  EXPECT_EQ(followed[50][0].box.center.x(), 250);
  // Hand boxes must cover every frame.
  std::vector<std::optional<OrientedBox>> short_hand(3);
  EXPECT_THAT([&] { GateDetections(rest, 1, 320, GateOptions{}, &stats, &short_hand); },
              testing::ThrowsMessage<Error>(testing::HasSubstr("3 hand boxes for 80 frames")));
}

TEST(Gating, AConfidentDetectionOnTheHandsPathWinsOverAWeakOneInTheGate) {
  // A piece rests at (50, 100), seen at 0.9. In frames 20-34 the hand (an 80 px box at (75, 100))
  // hides it, and weak detections of its class (0.1: another piece near the hand) slide from
  // (53, 100) to (95, 100), each inside the gate of the one before, and go on at (95, 100) to frame
  // 60. From frame 35 the piece is seen again where it rested. The track returns to it there (a
  // restart, confirmed by the next frames); without the rule it stays on the weak detections.
  const int n = 70;
  std::vector<FrameDetections> dets(n);
  std::vector<std::optional<OrientedBox>> hand(n);
  for (int f = 0; f < n; ++f) {
    auto& d = dets[static_cast<std::size_t>(f)];
    if (f < 20 || f >= 35) d.push_back(Det(50, 100, 0.9f));
    if (f >= 20 && f <= 60) d.push_back(Det(std::min(95.0, 53.0 + 3.0 * (f - 20)), 100, 0.1f));
    if (f >= 15 && f <= 60) hand[static_cast<std::size_t>(f)] = HandAt(75, 100, 80, 40);
  }
  GateStats stats;
  const auto kept = GateDetections(dets, 1, 320, GateOptions{}, &stats, &hand, -1);
  for (int f = 35; f < n; ++f) {
    ASSERT_EQ(kept[static_cast<std::size_t>(f)].size(), 1u) << f;
    EXPECT_EQ(kept[static_cast<std::size_t>(f)][0].box.center.x(), 50) << f;
  }
  EXPECT_EQ(stats.restarts[0], 1);
  GateOptions off;
  off.confident_overrides_weak = false;
  const auto plain = GateDetections(dets, 1, 320, off, &stats, &hand, -1);
  ASSERT_EQ(plain[50].size(), 1u);
  EXPECT_EQ(plain[50][0].box.center.x(), 95);
  // Without hand boxes the rule does not apply (no path to check it against).
  const auto blind = GateDetections(dets, 1, 320, GateOptions{}, &stats);
  ASSERT_EQ(blind[50].size(), 1u);
  EXPECT_EQ(blind[50][0].box.center.x(), 95);
}

// A piece rests at (50, 100), seen at 0.9; the hand (an 80 px box around it) comes to it at frame
// 15 and from frame 20 carries it to (150, 100) at 4 px a frame, the piece seen only weakly (0.1)
// under the fingers, then seen at 0.9 where it is left. A confident false detection of its class
// (0.5) sits at (120, 60) from frame 30, where the hand passes, outside the track's gate. It is
// not where the piece rested when the hand came, so the carried piece's weak detections hold the
// track; the false one would take it if any confident detection on the hand's path could.
TEST(Gating, ACarriedPiecesWeakDetectionsHoldAgainstAConfidentOneElsewhere) {
  const int n = 70;
  std::vector<FrameDetections> dets(n);
  std::vector<std::optional<OrientedBox>> hand(n);
  for (int f = 0; f < n; ++f) {
    const double x = 50 + 4.0 * std::clamp(f - 20, 0, 25);
    auto& d = dets[static_cast<std::size_t>(f)];
    d.push_back(Det(x, 100, f < 20 || f > 45 ? 0.9f : 0.1f));
    if (f >= 30) d.push_back(Det(120, 60, 0.5f));
    if (f >= 15 && f <= 48) hand[static_cast<std::size_t>(f)] = HandAt(x, 100, 80, 80);
  }
  GateStats stats;
  const auto kept = GateDetections(dets, 1, 320, GateOptions{}, &stats, &hand, -1);
  for (int f = 0; f < n; ++f) {
    ASSERT_EQ(kept[static_cast<std::size_t>(f)].size(), 1u) << f;
    EXPECT_EQ(kept[static_cast<std::size_t>(f)][0].box.center.y(), 100) << f;
  }
  EXPECT_EQ(stats.restarts[0], 0);
}

// A piece rests at (50, 100), seen at 0.8 with its box jittering 3 px up and down; a weak
// detection of its class (0.06) sits steady at (50, 100), nearer the prediction, and from frame 20
// slides away at 2 px a frame (another piece carried past). The track keeps the confident
// detections; without `prefer_confident` it takes the weak one and follows it away.
TEST(Gating, AConfidentDetectionInTheGateWinsOverANearerWeakOne) {
  const int n = 60;
  std::vector<FrameDetections> dets(n);
  for (int f = 0; f < n; ++f) {
    auto& d = dets[static_cast<std::size_t>(f)];
    d.push_back(Det(50, f % 2 == 1 ? 103 : 97, 0.8f));
    d.push_back(Det(f < 20 ? 50 : 50 + 2.0 * (f - 20), 100, 0.06f));
  }
  GateStats stats;
  const auto kept = GateDetections(dets, 1, 320, GateOptions{}, &stats);
  for (int f = 0; f < n; ++f) {
    ASSERT_EQ(kept[static_cast<std::size_t>(f)].size(), 1u) << f;
    EXPECT_EQ(kept[static_cast<std::size_t>(f)][0].box.center.x(), 50) << f;
    EXPECT_EQ(kept[static_cast<std::size_t>(f)][0].confidence, 0.8f) << f;
  }
  GateOptions off;
  off.prefer_confident = false;
  const auto plain = GateDetections(dets, 1, 320, off, &stats);
  ASSERT_EQ(plain[59].size(), 1u);
  EXPECT_EQ(plain[59][0].box.center.x(), 50 + 2.0 * 39);
  EXPECT_EQ(plain[59][0].confidence, 0.06f);
}

}  // namespace
}  // namespace cad2skill::trajectory
