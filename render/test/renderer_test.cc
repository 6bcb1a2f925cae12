// Both renderers behind render::Renderer: the same scene moved by SetInstancePoses gives the
// same instance ids from each as from a scene set with those poses directly.
#include "render/renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "assets/primitives.h"
#include "core/error.h"
#include "render/randomize.h"

namespace cad2skill::render {
namespace {

RenderScene Scene(double x) {
  RenderScene s;
  SurfaceMaterial m;
  m.color_a = {0.6f, 0.5f, 0.4f};
  s.room_material = m;
  Pose a = Pose::Identity(), b = Pose::Identity();
  a.translation() = Eigen::Vector3d(x, 0.0, 0.05);
  b.translation() = Eigen::Vector3d(-0.1, 0.05, 0.05);
  s.instances.push_back({0, a, m});
  s.instances.push_back({0, b, m});
  return s;
}

TEST(Renderer, BothRenderersMoveInstancesLikeANewScene) {
  const Mesh box = assets::MakeBox({0.1, 0.08, 0.1});
  CameraIntrinsics cam = CameraIntrinsics{}.Resized(160, 120);
  const Pose world_from_camera = LookAt({0.3, -0.4, 0.6}, {0, 0, 0.03}, 0.0);
  RenderSettings settings;
  settings.spp = 1;
  settings.threads = 1;
  for (const char* name : {"pathtrace", "raster"}) {
    SCOPED_TRACE(name);
    const auto moved = MakeRenderer(name, {&box});
    const auto fresh = MakeRenderer(name, {&box});
    EXPECT_EQ(moved->name(), name);
    EXPECT_EQ(moved->noisy(), std::string(name) == "pathtrace");
    EXPECT_EQ(moved->path_tracer() != nullptr, std::string(name) == "pathtrace");
    moved->SetScene(Scene(0.0));
    const RenderResult before = moved->Render(cam, world_from_camera, settings);
    const RenderScene there = Scene(0.12);
    std::vector<Pose> poses;
    for (const auto& i : there.instances) poses.push_back(i.world_from_object);
    moved->SetInstancePoses(poses);
    fresh->SetScene(there);
    const RenderResult a = moved->Render(cam, world_from_camera, settings);
    const RenderResult b = fresh->Render(cam, world_from_camera, settings);
    int changed = 0;
    for (std::size_t p = 0; p < a.instance.size(); ++p) {
      ASSERT_EQ(a.instance.data()[p], b.instance.data()[p]) << p;
      ASSERT_EQ(a.depth.data()[p], b.depth.data()[p]) << p;
      changed += a.instance.data()[p] != before.instance.data()[p];
    }
    EXPECT_GT(changed, 100);  // the box did move in the image
    const auto mask_a = moved->RenderAmodalMask(0, cam, world_from_camera);
    const auto mask_b = fresh->RenderAmodalMask(0, cam, world_from_camera);
    EXPECT_TRUE(std::equal(mask_a.data(), mask_a.data() + mask_a.size(), mask_b.data()));
    EXPECT_THROW(moved->SetInstancePoses({Pose::Identity()}), Error);
  }
  EXPECT_THAT([&] { MakeRenderer("embree", {&box}); },
              testing::ThrowsMessage<UsageError>(testing::HasSubstr("got 'embree'")));
}

}  // namespace
}  // namespace cad2skill::render
