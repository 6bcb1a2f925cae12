#include "detect/obb_postprocess.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/support/oriented_boxes.h"

namespace cad2skill::detect {
namespace {

OrientedBox Box(double cx, double cy, double w, double h, double angle = 0) {
  return cad2skill::testing::Obb(cx, cy, w, h, angle);
}

TEST(ProbIou, KnownPairs) {
  // Two axis-aligned w x h boxes offset by dx along x: the covariances are diag(w^2/12, h^2/12),
  // so the Bhattacharyya distance is dx^2 / (8 w^2 / 12) = 1.5 dx^2 / w^2.
  const double w = 10, h = 4, dx = 2;
  const double bd = 1.5 * dx * dx / (w * w);
  // (Within 1e-6: the formula's 1e-7 guards shift the value slightly.)
  EXPECT_NEAR(ProbIou(Box(0, 0, w, h), Box(dx, 0, w, h)), 1 - std::sqrt(1 - std::exp(-bd) + 1e-7),
              1e-6);
  // Identical boxes: bd is clamped to 1e-7.
  EXPECT_NEAR(ProbIou(Box(5, 5, w, h, 0.3), Box(5, 5, w, h, 0.3)),
              1 - std::sqrt(1 - std::exp(-1e-7) + 1e-7), 1e-12);
  // A box and the same box with width and height swapped and a quarter turn: the same Gaussian.
  EXPECT_NEAR(ProbIou(Box(0, 0, w, h, 0.2), Box(0, 0, h, w, 0.2 + std::numbers::pi / 2)),
              ProbIou(Box(0, 0, w, h), Box(0, 0, w, h)), 1e-9);
  // Far apart: bd clamped to 100, IoU = 1 - sqrt(1 - e^-100 + 1e-7).
  EXPECT_NEAR(ProbIou(Box(0, 0, 4, 4), Box(1000, 0, 4, 4)), 1 - std::sqrt(1 + 1e-7), 1e-12);
  // Symmetric.
  EXPECT_NEAR(ProbIou(Box(0, 0, 8, 3, 0.4), Box(2, 1, 5, 5, 1.0)),
              ProbIou(Box(2, 1, 5, 5, 1.0), Box(0, 0, 8, 3, 0.4)), 1e-12);
}

TEST(FastNms, DropsBoxesOverlappedByAnyHigherScoredBoxEvenADroppedOne) {
  // A overlaps B, B overlaps C, A and C barely overlap. Greedy NMS would keep A and C; Fast-NMS
  // keeps only A, because C is overlapped by B, which scored higher (though B was dropped).
  const std::vector<OrientedBox> boxes = {Box(0, 0, 10, 10), Box(2, 0, 10, 10),
                                          Box(4.5, 0, 10, 10)};
  ASSERT_GE(ProbIou(boxes[0], boxes[1]), 0.7);
  ASSERT_GE(ProbIou(boxes[1], boxes[2]), 0.7);
  ASSERT_LT(ProbIou(boxes[0], boxes[2]), 0.7);
  EXPECT_EQ(FastNmsRotated(boxes, {0.9f, 0.8f, 0.7f}, 0.7), (std::vector<int>{0}));
  EXPECT_EQ(FastNmsRotated(boxes, {0.9f, 0.5f, 0.95f}, 0.7), (std::vector<int>{2, 0}));
}

TEST(Letterbox, GeometryAndRoundTrip) {
  const Letterbox a = Letterbox::Compute(640, 480, 640, 640);
  EXPECT_EQ(a.resized_width, 640);
  EXPECT_EQ(a.resized_height, 480);
  EXPECT_EQ(a.pad_top, 80);
  EXPECT_EQ(a.pad_bottom, 80);
  EXPECT_EQ(a.pad_left, 0);
  const Letterbox b = Letterbox::Compute(1280, 720, 640, 640);
  EXPECT_DOUBLE_EQ(b.scale, 0.5);
  EXPECT_EQ(b.resized_height, 360);
  EXPECT_EQ(b.pad_top, 140);
  // An odd padding: 641 x 479 into 640 x 640 resizes to 640 x 478, 162 rows of padding.
  const Letterbox c = Letterbox::Compute(641, 479, 640, 640);
  EXPECT_EQ(c.resized_width, 640);
  EXPECT_EQ(c.resized_height, 478);
  EXPECT_EQ(c.pad_top + c.pad_bottom, 162);
  // Padding 1: round(0.4) = 0 before, round(0.6) = 1 after.
  const Letterbox d = Letterbox::Compute(640, 639, 640, 640);
  EXPECT_EQ(d.pad_top, 0);
  EXPECT_EQ(d.pad_bottom, 1);
  for (const auto& l : {a, b, c, d}) {
    const Eigen::Vector2d p(123.25, 77.5);
    EXPECT_NEAR((l.ToImage(l.ToInput(p)) - p).norm(), 0, 1e-9);
  }
}

TEST(Decode, AKnownOutputTensorGivesKnownBoxes) {
  // nc = 2, N = 4 anchors, channel-major rows: cx, cy, w, h, score0, score1, angle.
  const int nc = 2, n = 4;
  std::vector<float> out(static_cast<std::size_t>((4 + nc + 1) * n), 0.f);
  const auto set = [&](int anchor, std::initializer_list<float> v) {
    int row = 0;
    for (float x : v) out[static_cast<std::size_t>(row++) * n + anchor] = x;
  };
  set(0, {320, 240, 100, 40, 0.9f, 0.1f, 0.3f});   // class 0
  set(1, {322, 240, 100, 40, 0.8f, 0.05f, 0.3f});  // duplicate of 0: suppressed
  set(2, {322, 240, 100, 40, 0.1f, 0.7f, 0.3f});   // same place, other class: kept
  set(3, {100, 100, 30, 60, 0.25f, 0.0f, 0.0f});   // not strictly above conf 0.25: dropped
  const Letterbox l = Letterbox::Compute(1280, 960, 640, 640);  // r = 0.5, pad 0 / 80
  const auto dets = DecodeObb(out.data(), nc, n, l, DecodeOptions{});
  ASSERT_EQ(dets.size(), 2u);
  EXPECT_EQ(dets[0].class_id, 0);
  EXPECT_FLOAT_EQ(dets[0].confidence, 0.9f);
  EXPECT_NEAR(dets[0].box.center.x(), 640, 1e-6);
  EXPECT_NEAR(dets[0].box.center.y(), (240 - 80) * 2, 1e-6);
  EXPECT_NEAR(dets[0].box.width, 200, 1e-6);
  EXPECT_NEAR(dets[0].box.height, 80, 1e-6);
  EXPECT_NEAR(dets[0].box.angle_rad, 0.3, 1e-6);
  EXPECT_EQ(dets[1].class_id, 1);
  // Width < height is regularized: swapped, angle + pi/2.
  set(3, {100, 100, 30, 60, 0.5f, 0.3f, 0.0f});
  const auto again = DecodeObb(out.data(), nc, n, l, DecodeOptions{});
  ASSERT_EQ(again.size(), 3u);
  EXPECT_NEAR(again[2].box.width, 120, 1e-6);
  EXPECT_NEAR(again[2].box.angle_rad, std::numbers::pi / 2, 1e-6);
  // Validation: one candidate per class above conf, so anchor 3 also counts as class 1.
  DecodeOptions val;
  val.conf = 0.01f;
  val.multi_label = true;
  const auto multi = DecodeObb(out.data(), nc, n, l, val);
  ASSERT_EQ(multi.size(), 4u);
  EXPECT_EQ(multi[3].class_id, 1);
  EXPECT_FLOAT_EQ(multi[3].confidence, 0.3f);
}

}  // namespace
}  // namespace cad2skill::detect
