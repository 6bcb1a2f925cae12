// `cad2skill generate`: CAD objects to an Ultralytics YOLO-OBB dataset. Per scene: drop
// (OUT/scenes/scene_NNNN.json), render (OUT/bop/NNNNNN/, the BOP layout with depth and masks),
// label (OUT/images, OUT/labels, OUT/meta/NNNNNN.json, written last). Scenes are split over
// shards by index (scene i belongs to shard i mod N); every file depends only on (config, scene),
// so the dataset is byte-identical whatever the shard count. Finalize writes data.yaml and the
// report once all scenes are done.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "dataset/project_config.h"
#include "dataset/render_scenes.h"

namespace cad2skill::dataset {

struct Shard {
  int index = 0;
  int count = 1;
};

// The shard from `--shard I/N` if given, else from the environment: SLURM_ARRAY_TASK_ID and
// SLURM_ARRAY_TASK_COUNT, JOB_COMPLETION_INDEX (Kubernetes Indexed Job; the count from
// `shard_count`), AWS_BATCH_JOB_ARRAY_INDEX and AWS_BATCH_JOB_ARRAY_SIZE; else 0/1. Throws
// UsageError on malformed values. `getenv` is injectable for tests.
Shard ResolveShard(const std::string& flag, int shard_count,
                   const std::function<const char*(const char*)>& getenv = std::getenv);

struct GenerateOptions {
  int scenes = 0;  // 0: the config's dataset size is not known, so this is required
  RenderOverrides render;
  Shard shard;
  bool finalize = true;  // after a single-shard run
  std::filesystem::path out;
  bool progress = false;  // a progress line on the terminal
  // A folder made by a run with other settings (manifest.json): an error naming what differs
  // (false), or emptied and made again (true: the pipeline's one-process generate stage).
  bool restart_if_changed = false;
};

struct GenerateSummary {
  int scenes_done = 0;     // made by this run
  int scenes_skipped = 0;  // already finished (resumed run)
  int images = 0;
  double physics_s = 0;       // the drops (beside the render: the next scene's drop overlaps it)
  double physics_wait_s = 0;  // of which the main loop waited for (the render stages: `render`)
  double annotate_s = 0;
  double total_s = 0;
  StageTimes render;
  bool finalized = false;
};

GenerateSummary RunGenerate(const ProjectConfig& config, const GenerateOptions& options);

// `cad2skill finalize OUT`: data.yaml and report from a generated folder's manifest and meta.
train_export::FinalizeSummary FinalizeGenerated(const std::filesystem::path& out);

}  // namespace cad2skill::dataset
