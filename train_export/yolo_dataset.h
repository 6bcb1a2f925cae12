// Ultralytics YOLO-OBB datasets from BOP-layout scenes (ours or BlenderProc's):
//   OUT/images/{train,val}/SSSSSS_VVVVVV.jpg   the image (hard link to the BOP file, or a copy)
//   OUT/labels/{train,val}/SSSSSS_VVVVVV.txt   one `class x1 y1 ... x4 y4` line per instance
//   OUT/meta/SSSSSS.json                       per scene: split, cameras, instances, boxes
//   OUT/data.yaml, OUT/report/                 written by Finalize
// The split is by scene, so the views of one room never straddle train and val.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/mesh.h"

namespace cad2skill::train_export {

enum class ObbSource { kVisibleMask, kFullMask, kMesh };

struct LabelConfig {
  ObbSource source = ObbSource::kVisibleMask;
  double min_visible_fraction = 0.1;  // BOP visib_fract; instances below are left out
  int min_visible_pixels = 30;        // visible pixels; instances below are left out
  double val_fraction = 0.2;
  bool dota = false;  // also write DOTA labels (labels_dota/)
  // Class names for the DOTA labels (set by the caller, not read from the config); without them
  // DOTA lines carry the class index.
  std::vector<std::string> names;
};

// Reads the `dataset:` section (obb_source: visible|full|mesh, min_visible_fraction,
// min_visible_pixels, val_fraction, dota).
LabelConfig ReadLabelConfig(ConfigNode& root);

// Validation scenes: the round(n * val_fraction) scenes of [0, n) with the smallest hash of
// (seed, scene), at least 1 and at most n - 1 when n >= 2 and 0 < val_fraction < 1. Depends only
// on (seed, n, val_fraction), never on shards.
bool IsValScene(std::uint64_t seed, int scene, int n_scenes, double val_fraction);

struct SceneLabels {
  int images = 0;
  int labels = 0;
  int skipped_instances = 0;  // below the visibility thresholds
};

// Converts one BOP scene folder (rgb/, mask_visib/ or mask/, scene_camera.json, scene_gt.json,
// scene_gt_info.json) into the YOLO layout under `out`, as scene `scene_index` of split `split`
// ("train" or "val"). `class_of_obj_id` maps BOP obj_id to a class index (-1: a distractor,
// rendered but never labelled nor listed in the scene's meta). Writes the scene's
// meta file last (its presence marks the scene as done). Throws Error naming the file and key.
// With ObbSource::kMesh, `meshes_by_class` gives each class's mesh (object frame, metres): the
// box is the minimum-area rectangle of its projected vertices.
SceneLabels ConvertBopScene(const std::filesystem::path& bop_scene, int scene_index,
                            const std::string& split, const std::map<int, int>& class_of_obj_id,
                            const LabelConfig& config, const std::filesystem::path& out,
                            const std::vector<const Mesh*>* meshes_by_class = nullptr);

std::filesystem::path MetaFile(const std::filesystem::path& out, int scene_index);

struct FinalizeSummary {
  int scenes = 0;
  int train_images = 0, val_images = 0;
  std::vector<int> instances_per_class;
};

// Writes data.yaml (train, val, nc, names; no `path:` key) and report/ (sample images with their
// boxes, class histogram, statistics) from the meta files. With expected_scenes > 0, fails
// naming the scenes whose meta file is missing.
FinalizeSummary Finalize(const std::filesystem::path& out, const std::vector<std::string>& names,
                         int expected_scenes);

// `export --from bop`: every scene folder under `bop_dir` into the YOLO layout, class names from
// `names` (else obj_NNNNNN by obj_id), then Finalize.
FinalizeSummary ExportFromBop(const std::filesystem::path& bop_dir,
                              const std::filesystem::path& out, std::vector<std::string> names,
                              const LabelConfig& config, std::uint64_t seed);

}  // namespace cad2skill::train_export
