#include "annotate/obb.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "assets/primitives.h"
#include "core/error.h"
#include "render/path_tracer.h"
#include "render/randomize.h"

namespace cad2skill::annotate {
namespace {

using ::testing::HasSubstr;

TEST(Obb, MinAreaRectOfARotatedRectangle) {
  OrientedBox truth;
  truth.center = {40, 30};
  truth.width = 20;
  truth.height = 8;
  truth.angle_rad = 0.4;
  const auto corners = truth.Corners();
  std::vector<Eigen::Vector2d> pts(corners.begin(), corners.end());
  pts.emplace_back(40, 30);  // interior points change nothing
  pts.emplace_back(45, 31);
  const OrientedBox b = MinAreaRect(pts);
  EXPECT_NEAR(b.Area(), truth.Area(), 1e-9);
  EXPECT_NEAR((b.center - truth.center).norm(), 0, 1e-9);
  EXPECT_NEAR(std::max(b.width, b.height), 20, 1e-9);
  EXPECT_THROW(MinAreaRect({}), Error);
}

TEST(Obb, MaskBoxesEncloseWholePixels) {
  Image<std::uint8_t> mask(32, 24, 1, 0);
  for (int y = 5; y < 10; ++y)
    for (int x = 10; x < 20; ++x) mask.at(x, y) = 255;
  const auto b = MaskOrientedBox(mask);
  ASSERT_TRUE(b);
  EXPECT_NEAR(b->Area(), 50, 1e-9);  // [10, 20] x [5, 10] in pixel corners
  EXPECT_NEAR(b->center.x(), 15, 1e-9);
  EXPECT_NEAR(b->center.y(), 7.5, 1e-9);
  Image<std::uint8_t> one(8, 8, 1, 0);
  one.at(3, 4) = 1;
  EXPECT_NEAR(MaskOrientedBox(one)->Area(), 1, 1e-9);  // a single pixel is a unit square
  EXPECT_FALSE(MaskOrientedBox(Image<std::uint8_t>(8, 8, 1, 0)));
}

TEST(Obb, RenderedCuboidBoxMatchesTheAnalyticProjection) {
  // A 25 x 25 x 50 mm cuboid lying on the floor, seen from above at an angle.
  const Eigen::Vector3d size(0.05, 0.025, 0.025);
  const Mesh cuboid = assets::MakeBox(size);
  render::PathTracer tracer({&cuboid});
  render::RenderScene scene;
  scene.room = false;
  scene.point_light = scene.ceiling_light = false;
  Pose world_from_cuboid(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()));
  world_from_cuboid.translation() = Eigen::Vector3d(0.01, -0.02, 0.0125);
  scene.instances.push_back({0, world_from_cuboid, {}});
  tracer.SetScene(scene);
  CameraIntrinsics cam;  // 640 x 480 Primesense
  const Pose world_from_camera = render::LookAt({0.05, -0.15, 0.35}, {0.01, -0.02, 0.0}, 0.3);
  const auto ids = tracer.RenderIds(cam, world_from_camera);
  const auto box = IdOrientedBox(ids.instance, 1);
  ASSERT_TRUE(box);
  // Analytic: the minimum-area rectangle of the projected corners, moved from the pixel-centre
  // convention of projection to the pixel-corner convention of boxes (+0.5).
  const Pose camera_from_cuboid = world_from_camera.inverse() * world_from_cuboid;
  std::vector<Eigen::Vector2d> projected;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d c(((k & 1) ? 0.5 : -0.5) * size.x(), ((k & 2) ? 0.5 : -0.5) * size.y(),
                            ((k & 4) ? 0.5 : -0.5) * size.z());
    projected.push_back(*cam.Project(camera_from_cuboid * c) + Eigen::Vector2d(0.5, 0.5));
  }
  const OrientedBox analytic = MinAreaRect(projected);
  ASSERT_GT(analytic.Area(), 2000);
  // Match corners up to the rectangle's symmetry (start corner and direction).
  const auto a = analytic.Corners(), r = box->Corners();
  double best = 1e9;
  for (int shift = 0; shift < 4; ++shift) {
    for (int dir : {1, -1}) {
      double worst = 0;
      for (int i = 0; i < 4; ++i) {
        worst = std::max(worst, (a[i] - r[((dir * i + shift) % 4 + 4) % 4]).norm());
      }
      best = std::min(best, worst);
    }
  }
  EXPECT_LT(best, 1.0) << "largest corner distance in pixels";
}

TEST(Obb, LabelLinesRoundTripAndClip) {
  OrientedBox b;
  b.center = {100, 50};
  b.width = 40;
  b.height = 20;
  b.angle_rad = 0.3;
  const std::string line = YoloObbLine(3, b, 640, 480);
  const YoloObbLabel l = ParseYoloObbLine(line, "x.txt:1");
  EXPECT_EQ(l.class_id, 3);
  const auto corners = b.Corners();
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(l.corners[k].x() * 640, corners[k].x(), 640 * 1e-6);
    EXPECT_NEAR(l.corners[k].y() * 480, corners[k].y(), 480 * 1e-6);
  }
  b.center = {2, 2};  // partly outside the image: corners clipped to [0, 1]
  const YoloObbLabel clipped = ParseYoloObbLine(YoloObbLine(0, b, 640, 480), "x.txt:2");
  for (const auto& c : clipped.corners) {
    EXPECT_GE(c.minCoeff(), 0.0);
    EXPECT_LE(c.maxCoeff(), 1.0);
  }
  try {
    ParseYoloObbLine("0 0.5 0.5 0.1 0.1", "y.txt:7");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("y.txt:7: expected 9 values"));
  }
  EXPECT_THROW(ParseYoloObbLine("a 0 0 0 0 0 0 0 0", "z"), Error);
  EXPECT_THROW(ParseYoloObbLine("1 0 0 0 0 0 0 0 1.5", "z"), Error);
}

// One pass over an id image gives each id the box one call per id gives.
TEST(Obb, IdBoxesInOnePassAreThoseOfOneCallPerId) {
  Image<std::uint16_t> ids(97, 61, 1, 0);
  // Overlapping discs and bars of five ids, drawn in turn; id 6 is beyond max_id.
  const int cx[6] = {20, 30, 70, 50, 10, 80}, cy[6] = {20, 30, 40, 10, 50, 55};
  const int radius[6] = {12, 9, 15, 6, 8, 5};
  for (int k = 0; k < 6; ++k)
    for (int y = 0; y < ids.height(); ++y)
      for (int x = 0; x < ids.width(); ++x)
        if ((x - cx[k]) * (x - cx[k]) + 3 * (y - cy[k]) * (y - cy[k]) <= radius[k] * radius[k] ||
            (k == 3 && y == 44 && x > 5))
          ids.at(x, y) = static_cast<std::uint16_t>(k + 1);
  const auto boxes = IdOrientedBoxes(ids, 7);
  ASSERT_EQ(boxes.size(), 7u);
  for (std::uint16_t id = 1; id <= 7; ++id) {
    const auto one = IdOrientedBox(ids, id);
    ASSERT_EQ(one.has_value(), boxes[id - 1u].has_value()) << id;
    if (!one) continue;
    EXPECT_EQ(one->center, boxes[id - 1u]->center) << id;
    EXPECT_EQ(one->width, boxes[id - 1u]->width) << id;
    EXPECT_EQ(one->height, boxes[id - 1u]->height) << id;
    EXPECT_EQ(one->angle_rad, boxes[id - 1u]->angle_rad) << id;
  }
  EXPECT_FALSE(boxes[6].has_value());             // id 7 is nowhere
  EXPECT_EQ(IdOrientedBoxes(ids, 2).size(), 2u);  // ids above max_id are left out
}

}  // namespace
}  // namespace cad2skill::annotate
