// The rasterizer against the path tracer on the same scene and camera: depth within 1 mm where
// both see a surface, instance ids on at least 99% of pixels.
#include "render/rasterizer.h"

#include <gtest/gtest.h>

#include "assets/primitives.h"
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
  for (const Eigen::Vector3d eye :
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
  // Amodal mask: at least the visible pixels.
  const Pose wfc = LookAt({0.3, -0.4, 0.6}, {0, 0, 0.03}, 0.0);
  const auto amodal = raster.RenderAmodalMask(0, cam, wfc);
  const auto ids = raster.Render(cam, wfc).instance;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (ids.at(x, y) == 1) ASSERT_GT(amodal.at(x, y), 0);
  EXPECT_FALSE(raster.renderer_name().empty());
}

}  // namespace
}  // namespace cad2skill::render
