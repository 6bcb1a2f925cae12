// The drop stage: N scenes of settled object poses, one JSON file per scene.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dataset/project_config.h"
#include "physics_drop/drop.h"
#include "scene/scene_record.h"

namespace cad2skill::dataset {

struct DropRunOptions {
  int scenes = 1;
  int first_scene = 0;
  int jobs = 1;  // worker threads; results do not depend on it
  std::filesystem::path out;
};

struct DropRunSummary {
  int written = 0;
  int skipped = 0;               // already present with the same config hash (resumed run)
  std::vector<int> not_at_rest;  // scenes that reached drop.max_time_s still moving, sorted
  double simulated_s = 0;        // over the written scenes
  double max_penetration_m = 0;
};

// File name of scene `index` in a drop folder: scene_0000.json.
std::string SceneFileName(int index);

// Drops scene `index` of a config: instance counts and poses from DeriveSeed(seed, kDrop, index),
// as a self-contained record (object meshes by absolute path).
scene::SceneRecord DropScene(const ProjectConfig& config, const physics_drop::Dropper& dropper,
                             int index);

// The scene record in `file` when it is there, parses and was made with the config of hash
// `config_hash`; nothing otherwise (missing, cut short by an interrupted run, another config).
std::optional<scene::SceneRecord> ReadFinishedScene(const std::filesystem::path& file,
                                                    const std::string& config_hash);

// Drops scenes [first_scene, first_scene + scenes) and writes OUT/scene_NNNN.json for each,
// plus the resolved config and manifest. A scene's file already there with the same config hash
// is kept (an interrupted run resumes). Results depend only on (seed, scene index).
DropRunSummary RunDrop(const ProjectConfig& config, const DropRunOptions& options);

}  // namespace cad2skill::dataset
