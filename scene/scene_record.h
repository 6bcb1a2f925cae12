// A dropped scene as written to and read from `scene_NNNN.json`: enough to render it alone
// (room, object meshes and their load options, every instance's pose).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/pose.h"
#include "scene/scene_config.h"

namespace cad2skill::scene {

struct PlacedInstance {
  int object = 0;  // class index into SceneRecord::objects
  Pose world_from_object = Pose::Identity();
  bool at_rest = false;
  bool left_room = false;
};

struct DropDiagnostics {
  double simulated_time_s = 0;
  bool all_at_rest = false;
  double max_penetration_m = 0;  // deepest contact penetration after settling
  std::vector<int> left_room;    // instance indices that fell out of the room
  int not_placed = 0;            // instances skipped: no collision-free spawn pose found
  int spawn_tries = 0;
};

struct SceneRecord {
  int index = 0;
  std::uint64_t seed = 0;  // the run's top-level seed
  std::string config_hash;
  RoomSpec room;
  std::vector<ObjectSpec> objects;
  std::vector<PlacedInstance> instances;
  DropDiagnostics diagnostics;
};

std::string SceneToJson(const SceneRecord& scene);
// Throws Error naming `source` and the offending key on malformed input.
SceneRecord SceneFromJson(const std::string& text, const std::string& source);
SceneRecord ReadSceneFile(const std::filesystem::path& file);

// A generated dataset's run record, `manifest.json`: the same bytes from every shard.
struct DatasetManifest {
  std::string version;
  std::uint64_t seed = 0;
  std::string config_hash;
  int scenes = 0;
  int views = 0;
  int spp = 0;
  std::string renderer;
  int width = 0, height = 0;
  std::vector<std::string> names;
};
std::string ManifestToJson(const DatasetManifest& m);
// Throws Error naming `source` and the key on anything but a `generate` manifest: counts of at
// least 1, a size of two positive integers, class names that are non-empty strings.
DatasetManifest ManifestFromJson(const std::string& text, const std::string& source);

}  // namespace cad2skill::scene
