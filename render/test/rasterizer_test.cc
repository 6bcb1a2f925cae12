// The rasterizer against the path tracer on the same scene and camera: depth within 1 mm where
// both see a surface, instance ids on at least 99% of pixels.
#include "render/rasterizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "assets/primitives.h"
#include "core/error.h"
#include "render/randomize.h"

namespace cad2skill::render {
namespace {

RenderScene Scene() {
  RenderScene s;
  s.room = true;
  SurfaceMaterial m;
  m.color_a = {0.6f, 0.5f, 0.4f};
  s.room_material = m;
  Pose a = Pose::Identity(), b = Pose::Identity(), c = Pose::Identity();
  a.translation() = Eigen::Vector3d(0.0, 0.0, 0.05);
  b.translation() = Eigen::Vector3d(0.12, 0.05, 0.03);
  b.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  c.translation() = Eigen::Vector3d(-0.1, -0.08, 0.04);
  c.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  s.instances.push_back({0, a, m});
  s.instances.push_back({1, b, m});
  s.instances.push_back({1, c, m});
  return s;
}

TEST(Rasterizer, DepthAndIdsAgreeWithThePathTracer) {
  const Mesh box = assets::MakeBox({0.1, 0.08, 0.1});
  const Mesh flat = assets::MakeBox({0.12, 0.05, 0.06});
  const RenderScene scene = Scene();
  PathTracer tracer({&box, &flat});
  tracer.SetScene(scene);
  Rasterizer raster({&box, &flat});
  raster.SetScene(scene);
  CameraIntrinsics cam;  // 640 x 480, the BOP camera
  for (const Eigen::Vector3d& eye :
       {Eigen::Vector3d(0.3, -0.4, 0.6), Eigen::Vector3d(-0.2, 0.1, 0.9)}) {
    const Pose world_from_camera = LookAt(eye, Eigen::Vector3d(0, 0, 0.03), 0.0);
    const RenderResult p = tracer.RenderIds(cam, world_from_camera);
    const RenderResult r = raster.Render(cam, world_from_camera);
    int same_id = 0, both = 0, within = 0, object_pixels = 0;
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        same_id += p.instance.at(x, y) == r.instance.at(x, y);
        object_pixels += p.instance.at(x, y) > 0;
        if (p.depth.at(x, y) > 0 && r.depth.at(x, y) > 0 &&
            p.instance.at(x, y) == r.instance.at(x, y)) {
          ++both;
          within += std::abs(p.depth.at(x, y) - r.depth.at(x, y)) <= 1e-3f;
        }
      }
    }
    const int n = cam.width * cam.height;
    EXPECT_GT(object_pixels, 2000);
    EXPECT_GE(same_id, 0.99 * n) << same_id << " of " << n;
    EXPECT_GT(both, 0.9 * n);
    EXPECT_EQ(within, both);
  }
  // Amodal mask: at least the visible pixels; its pixel count, counted without the mask, is the
  // mask's (for each instance, from a view where they hide each other and one that cuts one).
  const Pose wfc = LookAt({0.3, -0.4, 0.6}, {0, 0, 0.03}, 0.0);
  for (const Pose& view : {wfc, LookAt({0.25, 0.1, 0.12}, {0, 0, 0.03}, 0.0)}) {
    for (int k = 0; k < 3; ++k) {
      const auto mask = raster.RenderAmodalMask(k, cam, view);
      const int n = static_cast<int>(
          std::count_if(mask.data(), mask.data() + mask.size(), [](auto v) { return v != 0; }));
      EXPECT_GT(n, 0) << k;
      EXPECT_EQ(raster.AmodalPixelCount(k, cam, view), n) << k;
    }
  }
  EXPECT_THROW(raster.AmodalPixelCount(3, cam, wfc), Error);
  const auto amodal = raster.RenderAmodalMask(0, cam, wfc);
  const auto ids = raster.Render(cam, wfc).instance;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      if (ids.at(x, y) == 1) {
        ASSERT_GT(amodal.at(x, y), 0);
      }
    }
  }
  EXPECT_FALSE(raster.renderer_name().empty());
}

// The depth pre-pass leaves each pixel to the first surface drawn at its nearest depth, as a
// plain GL_LESS pass does: two instances of one mesh at one pose (every depth a tie) show the
// first one's id and colour everywhere, with shadows on and off, and the amodal mask of the
// second covers the same pixels.
TEST(Rasterizer, TiesAtTheNearestDepthGoToTheFirstDrawn) {
  const Mesh box = assets::MakeBox({0.1, 0.08, 0.1});
  RenderScene scene;
  scene.room = true;
  SurfaceMaterial first, second;
  first.color_a = {0.8f, 0.1f, 0.1f};
  second.color_a = {0.1f, 0.1f, 0.8f};
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(0.0, 0.0, 0.05);
  scene.instances.push_back({0, pose, first});
  scene.instances.push_back({0, pose, second});
  CameraIntrinsics cam = CameraIntrinsics{}.Resized(160, 120);
  const Pose wfc = LookAt({0.3, -0.4, 0.6}, {0, 0, 0.03}, 0.0);
  for (const bool shadows : {true, false}) {
    RasterSettings settings;
    settings.shadows = shadows;
    Rasterizer raster({&box}, settings);
    raster.SetScene(scene);
    const RenderResult r = raster.Render(cam, wfc);
    const auto amodal = raster.RenderAmodalMask(1, cam, wfc);
    int first_px = 0, second_px = 0, red = 0, mask_differs = 0;
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        const int id = r.instance.at(x, y);
        first_px += id == 1;
        second_px += id == 2;
        red += id == 1 && r.color.at(x, y, 0) > r.color.at(x, y, 2);
        mask_differs += (amodal.at(x, y) > 0) != (id == 1);
      }
    }
    EXPECT_GT(first_px, 500) << "shadows " << shadows;
    EXPECT_EQ(second_px, 0) << "shadows " << shadows;
    EXPECT_EQ(red, first_px) << "shadows " << shadows;
    EXPECT_EQ(mask_differs, 0) << "shadows " << shadows;
  }
}

// Radiance of a floor pixel, seen straight down from above.
struct FloorProbe {
  Rasterizer& raster;
  CameraIntrinsics cam;
  Pose world_from_camera;
  float At(const Eigen::Vector3d& p_world) {
    const RenderResult r = raster.Render(cam, world_from_camera);
    const auto px = cam.Project(world_from_camera.inverse() * p_world);
    const int x = static_cast<int>(std::lround(px->x())),
              y = static_cast<int>(std::lround(px->y()));
    EXPECT_EQ(r.instance.at(x, y), 0) << "probe must see the floor";
    return r.color.at(x, y, 1);
  }
};

RenderScene ShadowScene() {
  RenderScene s;
  s.room_material.color_a = {0.5f, 0.5f, 0.5f};
  s.room_material.specular = 0;  // Lambertian floor: the known answer is albedo / pi * E
  SurfaceMaterial m;
  m.specular = 0;
  Pose cube = Pose::Identity();
  cube.translation() = Eigen::Vector3d(0, 0, 0.05);
  s.instances.push_back({0, cube, m});
  return s;
}

TEST(Rasterizer, PointLightShadowAndIrradianceHaveTheirKnownValues) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  RasterSettings settings;
  settings.ambient = 0;
  Rasterizer raster({&box}, settings);
  RenderScene s = ShadowScene();
  s.ceiling_light = false;
  s.lights.point_position = {0.4f, 0.f, 0.25f};
  s.lights.point_radius_m = 0.01f;
  s.lights.point_intensity = {2.f, 2.f, 2.f};
  raster.SetScene(s);
  CameraIntrinsics cam;
  FloorProbe probe{raster, cam, LookAt({-0.15, 0.15, 1.0}, {-0.15, 0.15, 0}, 0.0)};
  // (-0.15, 0, 0) lies on the line from the light through the cube: in shadow.
  const float shadowed = probe.At({-0.15, 0.0, 0.0});
  const Eigen::Vector3d lit(-0.15, 0.3, 0.0);
  const Eigen::Vector3d l = Eigen::Vector3d(0.4, 0, 0.25) - lit;
  const double expected = 0.5 / std::numbers::pi * 2.0 * (l.z() / l.norm()) / l.squaredNorm();
  EXPECT_NEAR(probe.At(lit), expected, 0.01 * expected);
  EXPECT_LT(shadowed, 0.02 * expected);
  // Without shadows the same pixel is lit.
  RasterSettings no_shadows = settings;
  no_shadows.shadows = false;
  Rasterizer flat({&box}, no_shadows);
  flat.SetScene(s);
  FloorProbe probe2{flat, cam, probe.world_from_camera};
  EXPECT_GT(probe2.At({-0.15, 0.0, 0.0}), 0.5 * expected);
}

TEST(Rasterizer, CeilingShadowDarkensTheFloorBesideAnObject) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  RasterSettings settings;
  settings.ambient = 0;
  Rasterizer raster({&box}, settings);
  RenderScene s = ShadowScene();
  s.point_light = false;
  raster.SetScene(s);
  CameraIntrinsics cam;
  FloorProbe probe{raster, cam, LookAt({0.2, 0.0, 1.0}, {0.2, 0.0, 0}, 0.0)};
  const float far = probe.At({0.35, 0.0, 0.0});
  const float beside = probe.At({0.052, 0.0, 0.0});  // 2 mm from the cube's face
  // Half the ceiling (x < -0.95 m, 34%, and the quadrant model's 50%) is hidden there.
  EXPECT_GT(beside, 0.3 * far);
  EXPECT_LT(beside, 0.8 * far);
  EXPECT_GT(far, 0);
}

TEST(Rasterizer, RoomMaterialPatternsAreBakedFromTheMaterialCode) {
  const Mesh box = assets::MakeBox({0.1, 0.1, 0.1});
  RasterSettings settings;
  settings.normals = true;
  Rasterizer raster({&box}, settings);
  RenderScene s = ShadowScene();
  s.room_material.pattern = Pattern::kChecker;
  s.room_material.color_a = {0.9f, 0.1f, 0.1f};
  s.room_material.color_b = {0.1f, 0.1f, 0.9f};
  s.room_material.scale_m = 0.25f;
  raster.SetScene(s);
  CameraIntrinsics cam;
  const Pose wfc = LookAt({0.3, 0.3, 1.2}, {0.3, 0.3, 0}, 0.0);
  const RenderResult r = raster.Render(cam, wfc);
  int checked = 0;
  for (int y = 20; y < cam.height; y += 40) {
    for (int x = 20; x < cam.width; x += 40) {
      if (r.instance.at(x, y) != 0) continue;
      const Eigen::Vector3d ray = wfc.linear() * cam.Unproject(x, y, 1.0);
      const Eigen::Vector3d p = wfc.translation() + ray * (-wfc.translation().z() / ray.z());
      const SurfacePoint sp = Evaluate(s.room_material, p.head<2>().cast<float>());
      // Texel size 4 mm: away from the pattern's edges the baked albedo is the material's.
      const float u = static_cast<float>(p.x() / 0.25), v = static_cast<float>(p.y() / 0.25);
      if (std::abs(u - std::round(u)) < 0.05f || std::abs(v - std::round(v)) < 0.05f) continue;
      EXPECT_NEAR(r.albedo.at(x, y, 0), sp.bsdf.base_color.x(), 0.02) << x << "," << y;
      EXPECT_NEAR(r.albedo.at(x, y, 2), sp.bsdf.base_color.z(), 0.02) << x << "," << y;
      EXPECT_NEAR(r.normal.at(x, y, 2), 1.0, 1e-3);
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

}  // namespace
}  // namespace cad2skill::render
