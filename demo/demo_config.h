// The `simulate-demo` config: the objects (as in a dataset config), the task (which pieces go
// from which box to which), how the hand moves, the fixed camera, lights, rendering and the
// depth sensor's imperfections. Angles are degrees in the file (keys end in _deg).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/distribution.h"
#include "physics_drop/drop.h"
#include "render/material.h"
#include "scene/scene_config.h"

namespace cad2skill::demo {

struct HandConfig {
  std::array<double, 3> color = {0.80, 0.56, 0.45};  // skin, linear RGB
  double roughness = 0.6;
  double specular = 0.3;
  Eigen::Vector3d home{0.0, -0.55, 0.40};  // palm centre where the hand enters and leaves, world
  double yaw_deg = 90;                     // fingers along world +y (the person stands at -y)
  Distribution yaw_jitter_deg = Distribution::Uniform(-15, 15);
  Distribution speed_mps = Distribution::Uniform(0.30, 0.45);  // mean speed of a free motion
  double vertical_speed_factor = 0.5;                          // descents and lifts are slower
  double hover_m = 0.07;                                       // above the piece before descending
  double lift_m = 0.09;  // carried this high above the boxes' rims
  Distribution grasp_s = Distribution::Uniform(0.25, 0.45);    // closing on the piece
  Distribution release_s = Distribution::Uniform(0.20, 0.40);  // opening
  Distribution pause_s = Distribution::Uniform(0.10, 0.50);    // between pieces
  // A sleeved forearm from the wrist back towards the person, rising to the elbow, long enough
  // to leave the view: a real hand comes with an arm (the foreground tracker meets it).
  bool forearm = true;
  double forearm_length_m = 0.7;
  double forearm_width_m = 0.075;
  double forearm_pitch_deg = 20;
  std::array<double, 3> sleeve_color = {0.10, 0.12, 0.18};  // linear RGB
  // Skin and sleeve colours drawn per seed (skin between a light and a dark tone, the sleeve of
  // any hue); off: `color` and `sleeve_color`.
  bool random_colors = true;
};

struct TaskConfig {
  std::string source_box = "blueBox";
  std::string target_box = "grayBox";
  std::vector<std::string> pieces = {"cuboid", "star", "parallelogram", "octagon"};  // in order
  Eigen::Vector2d source_position{-0.16, 0.0};  // box centres on the table, world xy
  Eigen::Vector2d target_position{0.16, 0.0};
  double source_yaw_deg = 0;
  double target_yaw_deg = 0;
  Distribution piece_yaw_deg = Distribution::Uniform(-20, 20);  // initial and placed yaw
  double clearance_m = 0.004;  // between a piece and its slot's edge
  double lead_in_s = 1.0;      // scene without the hand at the start
  double lead_out_s = 1.0;     // and at the end
  double fps = 30;
  double settle_s = 1.0;  // Bullet time after a release
};

struct CameraSetup {
  std::string preset = "front";                        // front, high, left, right, side; or custom
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // custom: world position
  Eigen::Vector3d look_at = Eigen::Vector3d::Zero();   // custom: world point on the optical axis
  double inplane_deg = 0;
  CameraIntrinsics intrinsics;  // colour stream (depth is aligned to it)
};

// The room (scene.room: table top = floor, walls, ceiling light height) is read from `room:`.
struct SceneLookConfig {
  render::SurfaceMaterial table;  // floor of the room: the table top
  Eigen::Vector3f ceiling_radiance{4.0f, 3.9f, 3.7f};
  double ceiling_half_extent_m = 1.0;
  Eigen::Vector3d point_position{0.5, 0.6, 1.2};
  double point_power_w = 60;
  double object_roughness = 0.45;
  double object_specular = 0.5;
  double exposure = 1.0;  // linear radiance scale before the tone curve
  bool shadows = true;
  double ambient = 0.2;
  std::string renderer = "raster";  // or pathtrace (slow: reference frames)
  int spp = 16;                     // pathtrace: samples per pixel
  bool motion_blur = false;
  int motion_blur_samples = 4;
  double exposure_time_s = 0.016;
};

// Each effect can be switched off; all off gives the exact depth, quantised.
struct SensorConfig {
  double depth_scale = 0.001;  // metres per unit in depth/*.png
  double min_range_m = 0.2;
  double max_range_m = 4.0;
  bool noise = true;
  double noise_sigma_m = 0.0005;       // sigma = a + b z^2
  double noise_sigma_per_m2 = 0.0025;  // (b)
  bool edges = true;
  double edge_step_m = 0.015;  // a depth step this large marks an edge
  int edge_radius_px = 2;      // at 1280 px width; scaled with the image
  double edge_probability = 0.8;
  bool dark = true;
  double dark_luminance = 0.03;  // albedo luminance below this reads as dark
  double dark_probability = 0.9;
  bool specular = true;
  double specular_threshold = 0.6;  // radiance of the highlight
  double specular_probability = 0.9;
  bool motion = true;
  double motion_start_radps = 0.05;  // image-plane angular speed where dropouts start
  double motion_full_radps = 0.30;   // and where every reading is lost
};

struct TruthConfig {
  bool instance_masks = true;  // truth/instance/NNNNNN.png (16-bit instance ids)
  int min_label_pixels = 20;   // at 1280 px width; smaller visible parts get no label
};

struct DemoConfig {
  std::uint64_t seed = 1;
  scene::SceneSpec scene;
  physics_drop::DropConfig physics;
  TaskConfig task;
  HandConfig hand;
  CameraSetup camera;
  SceneLookConfig look;
  SensorConfig sensor;
  TruthConfig truth;
  std::string source;
  std::string resolved_yaml;
  std::string hash;
};

// Reads and checks the whole config; throws ConfigError listing every problem.
DemoConfig LoadDemoConfig(const std::filesystem::path& file,
                          const std::vector<std::string>& overrides = {});
DemoConfig LoadDemoConfigString(const std::string& text, const std::string& name,
                                const std::vector<std::string>& overrides = {});

// Names of the camera presets.
const std::vector<std::string>& CameraPresets();

}  // namespace cad2skill::demo
