// The demonstration as poses over time: boxes and pieces on the table, a hand that moves the
// pieces one by one with minimum-jerk motions, pieces that follow the hand from grasp to release
// and then settle under Bullet. Everything is decided here, before any frame is rendered, so the
// truth files and the rendered frames come from the same numbers.
#pragma once

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/mesh.h"
#include "core/pose.h"
#include "demo/demo_config.h"
#include "physics_drop/drop.h"
#include "scene/scene_config.h"

namespace cad2skill::demo {

// A proxy hand in its own frame: palm centre at the origin, palm facing -z, fingers reaching
// forward (+x) from the palm's front edge, the thumb along its side (a pinch grasp that holds a
// piece under the fingertips, 72 mm ahead of the palm centre).
Mesh MakeHandMesh();
// The forearm in the hand's frame: a box `width` wide and 0.8 x `width` deep from the wrist
// (x = -0.06) backwards (-x) and up by `pitch_rad`, `length` long.
Mesh MakeForearmMesh(double length_m, double width_m, double pitch_rad);

// The hand's colours for one demonstration (linear RGB): with `random_colors`, the skin between a
// light and a dark tone and the sleeve of any hue, drawn from the seed; else the config's.
struct HandColors {
  Eigen::Vector3d skin, sleeve;
};
// The ranges DrawHandColors draws from (also the training set's hand distractors): the skin
// uniformly between a light and a dark tone, the sleeve with any hue and saturation and value
// in these ranges.
inline constexpr double kSkinLight[3] = {0.80, 0.56, 0.45};
inline constexpr double kSkinDark[3] = {0.10, 0.05, 0.03};
inline constexpr double kSleeveSaturation[2] = {0.1, 0.9};
inline constexpr double kSleeveValue[2] = {0.03, 0.6};
HandColors DrawHandColors(const HandConfig& hand, std::uint64_t seed);

// Inside of an open box in its mesh frame: floor top, rim top and the inner walls, found by
// casting rays into the mesh from its centre.
struct BoxInterior {
  double floor_z = 0, rim_z = 0;
  Eigen::Vector2d inner_min = Eigen::Vector2d::Zero(), inner_max = Eigen::Vector2d::Zero();
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // of the mesh's bounds
};
BoxInterior FindBoxInterior(const Mesh& box, const std::string& name);

// Nearest hit of a ray with a posed mesh (Moller-Trumbore, every triangle); infinity for none.
double RayMesh(const Mesh& mesh, const Pose& world_from_mesh, const Eigen::Vector3d& origin,
               const Eigen::Vector3d& direction);

struct PieceEvents {
  std::string name;
  int object = 0;         // class index
  int instance = 0;       // index into Timeline::instance_object
  int grasp_frame = 0;    // first frame the piece moves with the hand
  int release_frame = 0;  // first frame the hand no longer holds it
  int settled_frame = 0;  // first frame from which it no longer moves
  Eigen::Vector3d grasp_position = Eigen::Vector3d::Zero();    // piece origin at grasp, world
  Eigen::Vector3d release_position = Eigen::Vector3d::Zero();  // piece origin at release, world
};

struct Timeline {
  double fps = 30;
  int frames = 0;
  std::vector<int> instance_object;                    // class of each instance
  std::vector<std::vector<Pose>> world_from_instance;  // [frame][instance]
  std::vector<bool> hand_present;                      // [frame]
  std::vector<Pose> world_from_hand;                   // [frame] (palm centre)
  std::vector<PieceEvents> pieces;                     // in task order
  Pose world_from_camera = Pose::Identity();
  std::string camera_preset;
  Eigen::Vector3d hand_home = Eigen::Vector3d::Zero();  // outside the view
  // Seconds of the hand's phases, summed over pieces (for the log).
  double reach_s = 0, carry_s = 0;

  double Time(int frame) const { return frame / fps; }
};

// Builds the whole demonstration. Throws Error when the target (or source) box cannot hold the
// pieces, or the camera does not see both boxes.
Timeline BuildTimeline(const DemoConfig& config, const std::vector<scene::LoadedObject>& objects,
                       const physics_drop::Dropper& physics);

}  // namespace cad2skill::demo
