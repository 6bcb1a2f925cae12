// A physically based path tracer on Embree 3: diffuse plus GGX specular, next-event estimation
// to the ceiling light and the point light combined with BSDF sampling by multiple importance
// sampling, Russian roulette, stratified pixel samples with a tent reconstruction filter. Each
// mesh's BVH is built once; a scene only rebuilds the top level. Results do not depend on the
// number of threads: every pixel draws from its own seed.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "render/material.h"

namespace cad2skill::render {

struct RenderInstance {
  int mesh = 0;  // index into the meshes the PathTracer was built with
  Pose world_from_object = Pose::Identity();
  SurfaceMaterial material;
};

struct Lights {
  // Emissive ceiling plane facing down, centred above the origin.
  Eigen::Vector3f ceiling_radiance{1.4f, 1.4f, 1.4f};  // W / (m^2 sr)
  float ceiling_height_m = 10.0f;
  float ceiling_half_extent_m = 3.0f;
  bool ceiling_visible_to_camera = false;  // camera rays see a plain grey surface instead
  // Spherical point light; invisible to camera rays, as lights are in Blender.
  Eigen::Vector3f point_position{1.0f, 0.0f, 1.0f};
  float point_radius_m = 0.25f;
  Eigen::Vector3f point_intensity{5.0f, 5.0f, 5.0f};  // W / sr
  Eigen::Vector3f background{0.02f, 0.02f, 0.02f};    // radiance of rays that leave the scene
};

// What the renderer draws. The room is optional (tests render analytic scenes without it).
struct RenderScene {
  bool room = true;
  float room_half_extent_m = 2.0f;
  float room_wall_height_m = 4.0f;
  SurfaceMaterial room_material;
  std::vector<RenderInstance> instances;
  Lights lights;
  bool point_light = true;
  bool ceiling_light = true;
};

struct RenderSettings {
  int spp = 16;
  int max_bounces = 3;
  int threads = 0;  // 0: all hardware threads
  bool russian_roulette = true;
  // After the first vertex, sample one light per vertex instead of both: 30% fewer shadow rays,
  // 5-10% faster here, about 1 dB lower PSNR at the same samples (docs/rendering.md).
  bool light_selection = false;
  std::uint64_t seed = 0;
  // Paths traced together (1-16): the camera samples of that many neighbouring pixels go
  // through Embree as one packet at each depth, and their shading runs over the packet's lanes
  // (render/path_lanes.h). The image is the same for every value (each pixel draws its own
  // random numbers in an order that depends on its own path alone, and every lane rounds as
  // the others); 16 is the fastest here.
  int packet = 16;
};

// Per-pixel outputs. Colour is linear radiance averaged over the samples; the rest come from
// one ray through each pixel centre: exact and noise-free.
struct RenderResult {
  Image<float> color;             // 3 channels, linear
  Image<float> variance;          // variance of the pixel mean (luminance)
  Image<float> depth;             // planar depth (camera z) in metres; 0 where nothing is hit
  Image<std::uint16_t> instance;  // 0: room or nothing; k + 1: instance k
  Image<float> normal;            // world-space shading normal, 3 channels
  Image<float> albedo;            // base colour, 3 channels
  // First-hit base colour averaged over the same samples (and filter) as `color`: what the
  // denoiser divides by, so that texture edges inside a pixel cancel.
  Image<float> sample_albedo;
  Image<float> specular;   // rasterizer only: luminance of the lights' specular reflection
  std::uint64_t rays = 0;  // rays traced (intersection and occlusion), all kinds
  std::uint64_t camera_rays = 0, bounce_rays = 0, shadow_rays = 0;
};

// Raw Embree throughput on the current scene, for benchmarks: rays per second for primary rays,
// diffuse bounce rays and shadow rays, traced single and in 16-wide packets.
struct RayThroughput {
  double primary_single = 0, bounce_single = 0, shadow_single = 0;
  double primary_packet = 0, bounce_packet = 0, shadow_packet = 0;
};
class PathTracer;
RayThroughput MeasureRayThroughput(const PathTracer& tracer, const CameraIntrinsics& camera,
                                   const Pose& world_from_camera, int threads);

class PathTracer {
 public:
  // Scenes whose instances have up to `flat_triangles` triangles in all are traced as one BVH
  // over the triangles in world coordinates (built per scene); larger ones as Embree instances
  // of each mesh's BVH. Both give the same images up to rounding. Measured (docs/rendering.md):
  // the flat BVH is faster for scenes of small meshes, slower from a few hundred thousand
  // triangles in all.
  static constexpr std::size_t kFlatTriangles = std::size_t{1} << 17;
  explicit PathTracer(const std::vector<const Mesh*>& meshes,
                      std::size_t flat_triangles = kFlatTriangles);
  ~PathTracer();
  PathTracer(const PathTracer&) = delete;
  PathTracer& operator=(const PathTracer&) = delete;

  // Rebuilds the top level for a scene (the meshes' BVHs are kept).
  void SetScene(const RenderScene& scene);

  RenderResult Render(const CameraIntrinsics& camera, const Pose& world_from_camera,
                      const RenderSettings& settings) const;

  // Instance ids and depth only (primary rays through pixel centres).
  RenderResult RenderIds(const CameraIntrinsics& camera, const Pose& world_from_camera,
                         int threads = 0) const;

  // The full (amodal) mask of one instance: where it would be seen with nothing in front.
  Image<std::uint8_t> RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                       const Pose& world_from_camera) const;

  // Nearest hit distance along a ray (world frame); infinity when nothing is hit.
  float Distance(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction) const;

  struct Impl;

 private:
  friend RayThroughput MeasureRayThroughput(const PathTracer&, const CameraIntrinsics&, const Pose&,
                                            int);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cad2skill::render
