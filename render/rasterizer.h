// The second renderer: OpenGL 4.5 through EGL with no display (Mesa's surfaceless platform,
// llvmpipe, on this machine; the vendor's EGL on a GPU machine). Same scene description, camera,
// materials and lights as the path tracer: exact planar depth and instance ids from the same
// pixel centres; direct light from the ceiling and the point light with shadow maps, a GGX
// specular lobe, room materials baked to textures from the same procedural code, and a constant
// ambient term in place of indirect light. For video frames and quick datasets.
#pragma once

#include <memory>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "render/path_tracer.h"

namespace cad2skill::render {

struct RasterSettings {
  bool shadows = true;
  int point_shadow_size = 512;     // cube map face, pixels
  int ceiling_shadow_size = 1024;  // each of the ceiling's four shadow maps
  // The ceiling is split into 2 x 2 quadrants, each an area light with its own shadow map.
  // Indirect light is replaced by ambient radiance albedo / pi * ambient * E, E the direct
  // irradiance at the floor's centre.
  float ambient = 0.15f;
  int room_texture_size = 1024;  // texels along the floor; walls get half
  bool normals = false;          // also read back world normals and albedo
};

class Rasterizer {
 public:
  // Creates the EGL context; throws Error when no EGL display or GL 4.5 context is available.
  explicit Rasterizer(const std::vector<const Mesh*>& meshes, const RasterSettings& settings = {});
  ~Rasterizer();
  Rasterizer(const Rasterizer&) = delete;
  Rasterizer& operator=(const Rasterizer&) = delete;

  // Bakes the room material (when it changed) and stores lights and instances.
  void SetScene(const RenderScene& scene);
  // Moves instances without re-baking the room (video frames).
  void SetInstancePoses(const std::vector<Pose>& world_from_object);

  // Colour (linear), planar depth in metres (0 where nothing), instance ids (0 room or nothing,
  // k + 1 instance k), `specular`: luminance of the specular part; normals and albedo when
  // settings.normals.
  RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera);
  // Where instance `k` would be seen with nothing in front of it.
  Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                       const Pose& world_from_camera);
  // The number of pixels of that mask, counted by an occlusion query (no shading, no read
  // back); instances with a cut-out material are counted on the mask.
  int AmodalPixelCount(int instance, const CameraIntrinsics& camera, const Pose& world_from_camera);
  // "llvmpipe (LLVM ...)", or the GPU's name.
  const std::string& renderer_name() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The number of a mask's pixels that are set.
int MaskPixelCount(const Image<std::uint8_t>& mask);

}  // namespace cad2skill::render
