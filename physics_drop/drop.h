// Drop objects into the room with Bullet and return their settled poses, as BlenderProc's
// BOP-challenge recipe does with PyBullet: random positions in a box above the floor, uniform
// random rotations, overlap rejected with a real collision test, then simulated until at rest.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/config.h"
#include "core/pose.h"
#include "core/rng.h"
#include "scene/scene_config.h"
#include "scene/scene_record.h"

namespace cad2skill::physics_drop {

struct DropConfig {
  double step_hz = 240;  // fixed simulation rate
  int solver_iterations = 20;
  double min_time_s = 0.5;  // simulate at least this long
  double max_time_s = 10;   // and at most this long
  // At rest: over the last `rest_window_s`, no pose sampled `rest_samples` times per window
  // (evenly, the window's start included) is farther than `rest_position_m` or turned more than
  // `rest_rotation_rad` from the current one. rest_samples 1 compares the window's ends only.
  double rest_window_s = 0.25;
  int rest_samples = 8;
  double rest_position_m = 0.002;
  double rest_rotation_rad = 0.01;
  // A body found at rest is handed to Bullet's deactivation at once (instead of after its two
  // seconds below the sleep speeds): its island sleeps when all of its bodies are slow, and
  // wakes when hit. The scene also ends when every body sleeps.
  bool sleep_at_rest = true;
  double mass_kg = 1.0;
  double friction = 1.0;
  double linear_damping = 0.99;
  double angular_damping = 0.99;
  double margin_m = 0.001;  // collision margin (hulls are shrunk by it)
  // A body slower than these for two seconds (or at rest, with sleep_at_rest) sleeps: frozen
  // until hit.
  double sleep_linear_mps = 0.01;
  double sleep_angular_radps = 0.05;
  Eigen::Vector3d spawn_min{-0.2, -0.2, 0.05};  // spawn box (world frame, metres)
  Eigen::Vector3d spawn_max{0.2, 0.2, 0.6};
  int max_spawn_tries = 100;   // per instance; an instance that cannot be placed is skipped
  int max_hull_vertices = 40;  // convex hulls are simplified to this many vertices
  // An object whose volume is below this fraction of its convex hull's counts as concave and
  // collides as a convex decomposition (collision: auto).
  double concavity_threshold = 0.8;
};

// Reads the `drop:` section. Violations are recorded in the document.
DropConfig ReadDropConfig(ConfigNode& root);

struct DropResult {
  std::vector<scene::PlacedInstance> instances;
  scene::DropDiagnostics diagnostics;
};

// Description of the collision shape built for one object.
struct CollisionInfo {
  bool decomposed = false;
  int parts = 1;
  int vertices = 0;         // total over parts
  double volume_ratio = 1;  // mesh volume / convex hull volume
};

// Holds one collision shape per object (built once) and drops scenes with it. Each Drop builds a
// fresh world, so results depend only on its arguments; Drop may run concurrently.
class Dropper {
 public:
  Dropper(const std::vector<scene::LoadedObject>& objects, const scene::RoomSpec& room,
          const DropConfig& config);
  ~Dropper();
  Dropper(const Dropper&) = delete;
  Dropper& operator=(const Dropper&) = delete;

  // Drops one instance per entry of `object_of_instance` (object indices), in that order, each
  // from a random collision-free pose in the spawn box.
  DropResult Drop(const std::vector<int>& object_of_instance, Rng& rng) const;

  // Simulates instances released at the given poses (no overlap check) until at rest.
  DropResult Settle(const std::vector<scene::PlacedInstance>& released) const;

  // Simulates the bodies for `frames` frames of `frame_dt` seconds (at step_hz inside) and
  // returns every body's pose after each frame: out[frame][body]. Bodies with `fixed` set are
  // static colliders (boxes on a table); the rest fall and collide. No rest check, no overlap
  // check.
  std::vector<std::vector<Pose>> Simulate(const std::vector<scene::PlacedInstance>& bodies,
                                          const std::vector<bool>& fixed, int frames,
                                          double frame_dt) const;

  const CollisionInfo& collision_info(int object) const;

 private:
  struct Impl;
  class World;
  std::unique_ptr<Impl> impl_;
};

// Draws each object's instance count from its distribution: the instance list of one scene.
std::vector<int> SampleInstances(const std::vector<scene::ObjectSpec>& objects, Rng& rng);

}  // namespace cad2skill::physics_drop
