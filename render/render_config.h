// The randomization and rendering sections of a config: `render:`, `lights:`, `materials:` and
// `camera:`. Angles are degrees in the config (keys end in _deg) and radians in the code.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/config.h"
#include "core/distribution.h"
#include "render/denoise.h"

namespace cad2skill::render {

struct LightsConfig {
  Distribution ceiling_strength = Distribution::Uniform(3, 6);  // radiance = strength * colour
  Distribution ceiling_color = Distribution::Uniform(0.5, 1);   // drawn per channel
  double ceiling_half_extent_m = 3.0;
  Distribution point_power_w = Distribution::Constant(200);  // intensity = P / (4 pi^2)
  double point_radius_m = 0.25;
  Distribution point_color = Distribution::Uniform(0.5, 1);  // per channel
  Distribution point_distance_m = Distribution::Uniform(1, 1.5);
  Distribution point_elevation_deg = Distribution::Uniform(5, 89);
  double background = 0.02;  // grey radiance of the sky
};

struct MaterialsConfig {
  std::filesystem::path textures_dir;  // ambientCG / cc_textures folder; empty: procedural only
  std::vector<std::string> families = {"noise",    "wood",   "tiles",  "plaster",
                                       "concrete", "fabric", "checker"};
  double texture_probability = 1.0;  // with textures_dir: chance of a texture over a family
  Distribution texture_scale_m = Distribution::Uniform(0.3, 1.5);  // size of one texture repeat
  Distribution object_roughness = Distribution::Uniform(0, 1);
  Distribution object_specular = Distribution::Uniform(0, 1);
  Distribution object_metallic = Distribution::Constant(0);
  double color_jitter = 0.05;  // each channel of a class colour times 1 + U(-j, j)
  // Objects drawn with their file's materials (appearance: file) keep its look, varied per
  // instance: hue turned by U(-j, j) of a full turn, saturation, value and roughness times
  // 1 + U(-j, j) (render::LookJitter).
  double file_hue_jitter = 0.02;
  double file_saturation_jitter = 0.1;
  double file_value_jitter = 0.1;
  double file_roughness_jitter = 0.2;
  double file_metallic_jitter = 0.0;  // metallic + U(-j, j), clamped to [0, 1]
  // With this probability an instance of such an object loses its file's look for a random
  // one: a material of a random family in `families` drawn flat (its first colour, roughness
  // and specular; both renderers draw objects' materials flat), the BOP recipe's distractor look.
  double file_replace_probability = 0.0;
};

struct CameraConfig {
  CameraIntrinsics intrinsics;  // width/height/fx/fy/cx/cy, or from intrinsics_json
  std::filesystem::path intrinsics_json;
  Distribution radius_m = Distribution::Uniform(0.5, 1.1);
  Distribution elevation_deg = Distribution::Uniform(5, 89);
  Distribution inplane_rot_deg = Distribution::Uniform(-45, 45);
  double min_distance_m = 0.3;  // reject a view that has anything closer
  int min_visible_instances = 3;
  int min_visible_pixels = 100;  // at full resolution
  int max_tries = 300;
  int poi_instances = 10;  // the point of interest is the instance nearest the mean of these
};

struct RenderConfig {
  std::string renderer = "pathtrace";  // pathtrace or raster (render/rasterizer.h)
  int views = 25;                      // camera views per scene
  int spp = 16;
  int max_bounces = 3;
  bool light_selection = false;  // one light per vertex after the first (faster, noisier)
  bool denoise = true;
  std::string image_format = "jpg";  // jpg or png
  int jpeg_quality = 95;
  int threads = 0;                // 0: all cores
  double depth_scale_m = 0.0001;  // depth PNG unit (0.1 mm, as BOP)
  bool amodal_masks = true;
  bool aovs = false;  // also write normals, albedo and instance ids
  DenoiseConfig denoiser;
  bool raster_shadows = true;    // raster: shadow maps
  double raster_ambient = 0.15;  // raster: ambient fraction in place of indirect light
};

struct RenderSetup {
  RenderConfig render;
  LightsConfig lights;
  MaterialsConfig materials;
  CameraConfig camera;
};

// Reads the four sections; violations are recorded in the document.
RenderSetup ReadRenderSetup(ConfigNode& root);

}  // namespace cad2skill::render
