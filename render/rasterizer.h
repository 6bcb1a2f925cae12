// The second renderer: OpenGL 4.5 through EGL with no display (Mesa's surfaceless platform,
// llvmpipe, on this machine; the vendor's EGL on a GPU machine). Same scene description and
// camera as the path tracer; exact planar depth and instance ids from the same pixel centres,
// and a direct-lighting colour (no shadows yet) for fast video frames.
#pragma once

#include <memory>
#include <vector>

#include "core/camera.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "render/path_tracer.h"

namespace cad2skill::render {

class Rasterizer {
 public:
  // Creates the EGL context; throws Error when no EGL display or GL 4.5 context is available.
  explicit Rasterizer(const std::vector<const Mesh*>& meshes);
  ~Rasterizer();
  Rasterizer(const Rasterizer&) = delete;
  Rasterizer& operator=(const Rasterizer&) = delete;

  void SetScene(const RenderScene& scene);
  // Colour (linear, direct light from the ceiling and the point light), planar depth in metres
  // (0 where nothing), instance ids (0 room or nothing, k + 1 instance k).
  RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera);
  // Where instance `k` would be seen with nothing in front of it.
  Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                       const Pose& world_from_camera);
  // "llvmpipe (LLVM ...)", or the GPU's name.
  const std::string& renderer_name() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace cad2skill::render
