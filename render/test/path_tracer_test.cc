#include "render/path_tracer.h"

#include <gtest/gtest.h>

#include "assets/primitives.h"
#include "render/randomize.h"

namespace cad2skill::render {
namespace {

Mesh Quad(float half) {
  Mesh m;
  m.positions = {{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

RenderScene Empty() {
  RenderScene s;
  s.room = false;
  s.point_light = false;
  s.ceiling_light = false;
  s.lights.background = Eigen::Vector3f::Zero();
  return s;
}

SurfaceMaterial Lambert(float albedo) {
  SurfaceMaterial m;
  m.color_a = Eigen::Vector3f::Constant(albedo);
  m.roughness_a = 1;
  m.specular = 0;
  return m;
}

CameraIntrinsics SmallCamera(int w = 64, int h = 48) {
  CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 60;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  return c;
}

// Camera at height `h` above the origin looking straight down (image x along world x).
Pose LookingDown(double h) {
  Pose p = Pose::Identity();
  p.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  p.translation() = Eigen::Vector3d(0, 0, h);
  return p;
}

TEST(PathTracer, WhiteFurnace) {
  const Mesh sphere = assets::MakeSphere(0.3);
  PathTracer tracer({&sphere});
  RenderScene s = Empty();
  s.lights.background = Eigen::Vector3f::Ones();
  s.instances.push_back({0, Pose::Identity(), Lambert(1.0f)});
  tracer.SetScene(s);
  RenderSettings settings;
  settings.spp = 16;
  settings.max_bounces = 3;
  const RenderResult r = tracer.Render(SmallCamera(), LookingDown(1.0), settings);
  int on_sphere = 0;
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) {
      on_sphere += r.instance.at(x, y) == 1;
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(r.color.at(x, y, c), 1.0f, 0.01f) << x << "," << y;
    }
  }
  EXPECT_GT(on_sphere, 500);
}

TEST(PathTracer, LambertianPlaneUnderAPointLightMatchesTheIrradiance) {
  const Mesh plane = Quad(5);
  PathTracer tracer({&plane});
  RenderScene s = Empty();
  s.point_light = true;
  s.lights.point_position = Eigen::Vector3f(0.2f, -0.1f, 0.8f);
  s.lights.point_radius_m = 0.005f;
  s.lights.point_intensity = Eigen::Vector3f(2, 1, 0.5f);
  const float albedo = 0.6f;
  s.instances.push_back({0, Pose::Identity(), Lambert(albedo)});
  tracer.SetScene(s);
  RenderSettings settings;
  settings.spp = 4;
  settings.max_bounces = 0;
  const CameraIntrinsics cam = SmallCamera();
  const Pose world_from_camera = LookingDown(1.5);
  const RenderResult r = tracer.Render(cam, world_from_camera, settings);
  for (auto [x, y] : {std::pair{32, 24}, {5, 5}, {60, 40}, {10, 44}}) {
    // The point on the plane seen through the pixel centre.
    const Eigen::Vector3d p = world_from_camera * cam.Unproject(x, y, 1.5);
    const Eigen::Vector3d to_light = s.lights.point_position.cast<double>() - p;
    const double cos_t = to_light.normalized().z();
    const double expected = albedo / std::numbers::pi * 2.0 * cos_t / to_light.squaredNorm();
    // The tent filter averages over neighbouring points; the irradiance is smooth at this scale.
    EXPECT_NEAR(r.color.at(x, y, 0), expected, 0.01 * expected) << x << "," << y;
    EXPECT_NEAR(r.color.at(x, y, 2), expected / 4, 0.01 * expected / 4);
  }
}

TEST(PathTracer, DepthOfAPlaneIsTheAnalyticValue) {
  const Mesh plane = Quad(5);
  PathTracer tracer({&plane});
  RenderScene s = Empty();
  Pose tilted = Pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  s.instances.push_back({0, tilted, Lambert(0.5f)});
  tracer.SetScene(s);
  const CameraIntrinsics cam = SmallCamera();
  const Pose world_from_camera = LookingDown(1.2);
  const RenderResult r = tracer.RenderIds(cam, world_from_camera);
  // The plane through the origin with normal n = R e_z: along the pixel ray d (camera frame),
  // t solves n.(o + t d) = 0, and the planar depth is t d.z.
  const Eigen::Vector3d n = tilted.linear() * Eigen::Vector3d::UnitZ();
  for (int y = 0; y < 48; y += 7) {
    for (int x = 0; x < 64; x += 9) {
      const Eigen::Vector3d d = world_from_camera.linear() * cam.Unproject(x, y, 1.0);
      const Eigen::Vector3d o = world_from_camera.translation();
      const double z = -n.dot(o) / n.dot(d);  // d has camera-frame z = 1
      EXPECT_NEAR(r.depth.at(x, y), z, 1e-5) << x << "," << y;
      EXPECT_EQ(r.instance.at(x, y), 1);
    }
  }
}

// Pixel centres inside the convex polygon (counter-clockwise or clockwise).
bool Inside(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  int sign = 0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
    const double cross = (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
    const int s = cross > 0 ? 1 : (cross < 0 ? -1 : 0);
    if (s == 0) continue;
    if (sign == 0) sign = s;
    if (s != sign) return false;
  }
  return true;
}

std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> pts) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Eigen::Vector2d> h(2 * pts.size());
  std::size_t k = 0;
  const auto cross = [](const auto& o, const auto& a, const auto& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

TEST(PathTracer, InstanceMaskOfABoxMatchesItsProjection) {
  const Eigen::Vector3d size(0.12, 0.08, 0.05);
  const Mesh box = assets::MakeBox(size);
  PathTracer tracer({&box});
  RenderScene s = Empty();
  Pose world_from_box(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized()));
  world_from_box.translation() = Eigen::Vector3d(0.03, -0.02, 0.1);
  s.instances.push_back({0, world_from_box, Lambert(0.5f)});
  tracer.SetScene(s);
  CameraIntrinsics cam = SmallCamera(320, 240);
  cam.fx = cam.fy = 400;
  const Pose world_from_camera = LookAt({0.3, -0.4, 0.5}, {0.02, 0, 0.08}, 0.2);
  const RenderResult r = tracer.RenderIds(cam, world_from_camera);
  const Pose camera_from_box = world_from_camera.inverse() * world_from_box;
  std::vector<Eigen::Vector2d> corners;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d c(((k & 1) ? 0.5 : -0.5) * size.x(), ((k & 2) ? 0.5 : -0.5) * size.y(),
                            ((k & 4) ? 0.5 : -0.5) * size.z());
    corners.push_back(*cam.Project(camera_from_box * c));
  }
  const auto hull = ConvexHull(corners);
  int inter = 0, uni = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const bool analytic = Inside(hull, Eigen::Vector2d(x, y));
      const bool rendered = r.instance.at(x, y) == 1;
      inter += analytic && rendered;
      uni += analytic || rendered;
    }
  }
  ASSERT_GT(uni, 1000);
  EXPECT_GE(static_cast<double>(inter) / uni, 0.99);
  // The amodal mask of an unoccluded instance is its visible mask.
  const Image<std::uint8_t> amodal = tracer.RenderAmodalMask(0, cam, world_from_camera);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      ASSERT_EQ(amodal.at(x, y) > 0, r.instance.at(x, y) == 1) << x << "," << y;
    }
  }
}

TEST(PathTracer, AmodalMaskCoversWhatIsHidden) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  PathTracer tracer({&box});
  RenderScene s = Empty();
  Pose back = Pose::Identity(), front = Pose::Identity();
  front.translation() = Eigen::Vector3d(0.05, 0, 0.3);  // between the camera and the back box
  s.instances.push_back({0, back, Lambert(0.5f)});
  s.instances.push_back({0, front, Lambert(0.5f)});
  tracer.SetScene(s);
  CameraIntrinsics cam = SmallCamera(160, 120);
  cam.fx = cam.fy = 400;
  const RenderResult r = tracer.RenderIds(cam, LookingDown(1.0));
  const auto amodal = tracer.RenderAmodalMask(0, cam, LookingDown(1.0));
  int visible = 0, full = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      visible += r.instance.at(x, y) == 1;
      full += amodal.at(x, y) > 0;
      if (r.instance.at(x, y) == 1) {
        EXPECT_GT(amodal.at(x, y), 0);
      }
    }
  }
  EXPECT_GT(visible, 100);
  EXPECT_GT(full, visible + 300);
}

// The full room with both lights, a grey box (mesh 0) and a glossy sphere (mesh 1) beside it.
RenderScene BoxAndGlossySphere() {
  RenderScene s;
  s.room_material = RandomProcedural(Pattern::kTiles, *std::make_unique<Rng>(3));
  Pose p = Pose::Identity();
  p.translation() = Eigen::Vector3d(0, 0, 0.05);
  s.instances.push_back({0, p, Lambert(0.7f)});
  p.translation() = Eigen::Vector3d(0.1, 0.05, 0.05);
  SurfaceMaterial shiny = Lambert(0.3f);
  shiny.specular = 1;
  shiny.roughness_a = 0.2f;
  s.instances.push_back({1, p, shiny});
  return s;
}

TEST(PathTracer, ImagesAreIdenticalWithOneAndTwoThreads) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  const Mesh sphere = assets::MakeSphere(0.05, 12, 24);
  PathTracer tracer({&box, &sphere});
  tracer.SetScene(BoxAndGlossySphere());
  RenderSettings one, two;
  one.threads = 1;
  two.threads = 2;
  one.spp = two.spp = 4;
  const Pose cam = LookAt({0.5, -0.4, 0.4}, {0, 0, 0.05}, 0.1);
  const RenderResult a = tracer.Render(SmallCamera(), cam, one);
  const RenderResult b = tracer.Render(SmallCamera(), cam, two);
  EXPECT_TRUE(a.color == b.color);
  EXPECT_TRUE(a.variance == b.variance);
  EXPECT_TRUE(a.instance == b.instance);
  double sum = 0;
  for (std::size_t i = 0; i < a.color.size(); ++i) sum += a.color.data()[i];
  EXPECT_GT(sum, 0);
}

// A scene's triangles in one BVH in world coordinates (small scenes) and as Embree instances of
// each mesh's BVH (large ones) are the same geometry: the same ids, depth, amodal masks and
// image up to the rounding of moving the triangles instead of the rays.
TEST(PathTracer, FlatAndInstancedScenesTraceTheSameImage) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  const Mesh sphere = assets::MakeSphere(0.05, 12, 24);
  PathTracer flat({&box, &sphere}), instanced({&box, &sphere}, 0);
  RenderScene s = BoxAndGlossySphere();
  s.instances[1].world_from_object.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  flat.SetScene(s);
  instanced.SetScene(s);
  RenderSettings settings;
  settings.spp = 8;
  CameraIntrinsics cam = SmallCamera(96, 72);
  cam.fx = cam.fy = 150;
  const Pose view = LookAt({0.5, -0.4, 0.4}, {0, 0, 0.05}, 0.1);
  const RenderResult a = flat.Render(cam, view, settings);
  const RenderResult b = instanced.Render(cam, view, settings);
  const int n = cam.width * cam.height;
  int same_id = 0, same_mask = 0, objects = 0;
  double depth_err = 0, diff = 0, sum = 0;
  const auto mask_a = flat.RenderAmodalMask(1, cam, view);
  const auto mask_b = instanced.RenderAmodalMask(1, cam, view);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      same_mask += mask_a.at(x, y) == mask_b.at(x, y);
      objects += a.instance.at(x, y) > 0;
      if (a.instance.at(x, y) != b.instance.at(x, y)) continue;
      ++same_id;
      depth_err = std::max(depth_err, double{std::abs(a.depth.at(x, y) - b.depth.at(x, y))});
      for (int c = 0; c < 3; ++c) {
        diff += std::abs(a.color.at(x, y, c) - b.color.at(x, y, c));
        sum += b.color.at(x, y, c);
      }
    }
  EXPECT_GT(objects, n / 10);
  EXPECT_GE(same_id, n - 2) << n - same_id;
  EXPECT_GE(same_mask, n - 2) << n - same_mask;
  EXPECT_LT(depth_err, 1e-5) << depth_err;
  EXPECT_LT(diff / sum, 1e-3) << diff / sum;
}

// Camera samples of neighbouring pixels are traced together, one packet per depth: a pixel's
// colour does not depend on which paths share its packet (each pixel draws its own random
// numbers in the order a path traced alone would), including a last, partly filled packet, a
// packet of one, light selection and Russian roulette.
TEST(PathTracer, ImagesAreIdenticalForEveryPacketWidth) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  const Mesh sphere = assets::MakeSphere(0.05, 12, 24);
  PathTracer tracer({&box, &sphere});
  RenderScene s = BoxAndGlossySphere();
  s.instances[1].material.metallic = 0.5f;
  tracer.SetScene(s);
  CameraIntrinsics cam = SmallCamera();
  cam.width = 37;  // tiles of 16, 16 and 5 columns
  cam.cx = 18;
  const Pose world_from_camera = LookAt({0.5, -0.4, 0.4}, {0, 0, 0.05}, 0.1);
  RenderSettings settings;
  settings.spp = 6;
  settings.light_selection = true;
  settings.packet = 16;
  const RenderResult wide = tracer.Render(cam, world_from_camera, settings);
  for (const int packet : {1, 5, 7}) {
    SCOPED_TRACE(packet);
    settings.packet = packet;
    const RenderResult r = tracer.Render(cam, world_from_camera, settings);
    EXPECT_TRUE(r.color == wide.color);
    EXPECT_TRUE(r.variance == wide.variance);
    EXPECT_TRUE(r.sample_albedo == wide.sample_albedo);
    EXPECT_EQ(r.rays, wide.rays);
  }
  double sum = 0;
  for (std::size_t i = 0; i < wide.color.size(); ++i) sum += wide.color.data()[i];
  EXPECT_GT(sum, 0);
  settings.packet = 0;
  EXPECT_THROW(tracer.Render(cam, world_from_camera, settings), Error);
  settings.packet = 17;
  EXPECT_THROW(tracer.Render(cam, world_from_camera, settings), Error);
}

TEST(PathTracer, BadInput) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  PathTracer tracer({&box});
  EXPECT_THROW(tracer.RenderIds(SmallCamera(), Pose::Identity()), Error);  // no scene yet
  RenderScene s = Empty();
  s.instances.push_back({3, Pose::Identity(), Lambert(0.5f)});
  EXPECT_THROW(tracer.SetScene(s), Error);
}

}  // namespace
}  // namespace cad2skill::render
