#include "render/renderer.h"

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill::render {
namespace {

// The path tracer keeps the scene and rebuilds its top level once before the next query after
// the scene or the poses changed.
class PathTraceRenderer final : public Renderer {
 public:
  explicit PathTraceRenderer(const std::vector<const Mesh*>& meshes) : tracer_(meshes) {}

  std::string_view name() const override { return "pathtrace"; }
  bool noisy() const override { return true; }

  void SetScene(const RenderScene& scene) override {
    scene_ = scene;
    dirty_ = true;
  }
  void SetInstancePoses(const std::vector<Pose>& world_from_object) override {
    if (world_from_object.size() != scene_.instances.size())
      throw Error(fmt::format("renderer: {} poses for {} instances", world_from_object.size(),
                              scene_.instances.size()));
    for (std::size_t k = 0; k < world_from_object.size(); ++k)
      scene_.instances[k].world_from_object = world_from_object[k];
    dirty_ = true;
  }
  RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera,
                      const RenderSettings& settings) override {
    return Current().Render(camera, world_from_camera, settings);
  }
  Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                       const Pose& world_from_camera) override {
    return Current().RenderAmodalMask(instance, camera, world_from_camera);
  }
  const PathTracer* path_tracer() override { return &Current(); }

 private:
  const PathTracer& Current() {
    if (dirty_) tracer_.SetScene(scene_);
    dirty_ = false;
    return tracer_;
  }

  PathTracer tracer_;
  RenderScene scene_;
  bool dirty_ = true;
};

class RasterRenderer final : public Renderer {
 public:
  RasterRenderer(const std::vector<const Mesh*>& meshes, const RasterSettings& settings)
      : raster_(meshes, settings) {}

  std::string_view name() const override { return "raster"; }
  bool noisy() const override { return false; }

  void SetScene(const RenderScene& scene) override { raster_.SetScene(scene); }
  void SetInstancePoses(const std::vector<Pose>& world_from_object) override {
    raster_.SetInstancePoses(world_from_object);
  }
  RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera,
                      const RenderSettings&) override {
    return raster_.Render(camera, world_from_camera);
  }
  Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                       const Pose& world_from_camera) override {
    return raster_.RenderAmodalMask(instance, camera, world_from_camera);
  }
  int AmodalPixelCount(int instance, const CameraIntrinsics& camera,
                       const Pose& world_from_camera) override {
    return raster_.AmodalPixelCount(instance, camera, world_from_camera);
  }

 private:
  Rasterizer raster_;
};

}  // namespace

int Renderer::AmodalPixelCount(int instance, const CameraIntrinsics& camera,
                               const Pose& world_from_camera) {
  return MaskPixelCount(RenderAmodalMask(instance, camera, world_from_camera));
}

std::unique_ptr<Renderer> MakeRenderer(std::string_view name,
                                       const std::vector<const Mesh*>& meshes,
                                       const RasterSettings& raster) {
  if (name == "pathtrace") return std::make_unique<PathTraceRenderer>(meshes);
  if (name == "raster") return std::make_unique<RasterRenderer>(meshes, raster);
  throw UsageError(fmt::format("--renderer: expected pathtrace or raster, got '{}'", name));
}

}  // namespace cad2skill::render
