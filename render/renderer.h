// One interface over the two image renderers, the path tracer and the rasterizer: set the scene,
// move its instances, render a view, render the amodal mask of one instance. `MakeRenderer`
// picks one by the name the render config uses (`render.renderer`, `look.renderer`), so the
// dataset and the demonstration render with either through the same calls.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "render/path_tracer.h"
#include "render/rasterizer.h"

namespace cad2skill::render {

class Renderer {
 public:
  virtual ~Renderer() = default;

  // "pathtrace" or "raster".
  virtual std::string_view name() const = 0;
  // Whether the colour carries sampling noise for the denoiser (the path tracer's).
  virtual bool noisy() const = 0;

  virtual void SetScene(const RenderScene& scene) = 0;
  // Moves the scene's instances (one pose each, in the scene's order); the room, lights and
  // materials stay.
  virtual void SetInstancePoses(const std::vector<Pose>& world_from_object) = 0;

  // Colour (linear), planar depth, instance ids (k + 1 for instance k), and what the renderer
  // adds (the path tracer's variance and ray count, the rasterizer's specular luminance).
  // `settings` are the path tracer's samples, bounces, threads and seed; the rasterizer has none.
  virtual RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera,
                              const RenderSettings& settings) = 0;
  // Where instance `k` would be seen with nothing in front of it.
  virtual Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                               const Pose& world_from_camera) = 0;
  // The number of pixels of that mask (by default counted on it; the rasterizer counts them
  // without drawing the mask).
  virtual int AmodalPixelCount(int instance, const CameraIntrinsics& camera,
                               const Pose& world_from_camera);

  // The path tracer behind it, with the current scene, for ray queries (view sampling); null
  // for the rasterizer.
  virtual const PathTracer* path_tracer() { return nullptr; }
};

// `name`: "pathtrace" or "raster" (anything else: UsageError naming it). `raster` configures
// the rasterizer. Throws Error when the rasterizer has no EGL/OpenGL 4.5 context.
std::unique_ptr<Renderer> MakeRenderer(std::string_view name,
                                       const std::vector<const Mesh*>& meshes,
                                       const RasterSettings& raster = {});

}  // namespace cad2skill::render
