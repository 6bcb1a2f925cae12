#include "dataset/generate.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <future>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/rng.h"
#include "core/timer.h"
#include "core/version.h"
#include "dataset/drop_scenes.h"
#include "physics_drop/drop.h"
#include "render/object_look.h"
#include "scene/scene_record.h"
#include "train_export/bop.h"
#include "train_export/yolo_dataset.h"

namespace cad2skill::dataset {
namespace {

using Clock = SteadyClock;

int ParseNonNegative(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  int v = -1;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || v < 0) {
    throw UsageError(fmt::format("{}: expected a non-negative integer, got '{}'", what, text));
  }
  return v;
}

Shard Checked(Shard s, const std::string& source) {
  if (s.count < 1 || s.index < 0 || s.index >= s.count) {
    throw UsageError(
        fmt::format("{}: shard {} of {} is out of range (0 <= I < N)", source, s.index, s.count));
  }
  return s;
}

}  // namespace

Shard ResolveShard(const std::string& flag, int shard_count,
                   const std::function<const char*(const char*)>& getenv) {
  if (!flag.empty()) {
    const auto slash = flag.find('/');
    if (slash == std::string::npos) throw UsageError("--shard: expected I/N, got '" + flag + "'");
    return Checked({ParseNonNegative(flag.substr(0, slash), "--shard"),
                    ParseNonNegative(flag.substr(slash + 1), "--shard")},
                   "--shard " + flag);
  }
  const auto env = [&](const char* name) -> std::optional<int> {
    const char* v = getenv(name);
    if (!v || !*v) return std::nullopt;
    return ParseNonNegative(v, name);
  };
  if (const auto id = env("SLURM_ARRAY_TASK_ID")) {
    const auto count = env("SLURM_ARRAY_TASK_COUNT");
    if (!count) throw UsageError("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not");
    // Slurm arrays may start at an offset (--array=1-8): make the index relative to it.
    const auto min = env("SLURM_ARRAY_TASK_MIN");
    return Checked({*id - min.value_or(0), *count}, "SLURM_ARRAY_TASK_ID");
  }
  if (const auto id = env("JOB_COMPLETION_INDEX")) {
    if (shard_count < 1) {
      throw UsageError("JOB_COMPLETION_INDEX is set: give the job's completions as --shard-count");
    }
    return Checked({*id, shard_count}, "JOB_COMPLETION_INDEX");
  }
  if (const auto id = env("AWS_BATCH_JOB_ARRAY_INDEX")) {
    const auto size = env("AWS_BATCH_JOB_ARRAY_SIZE");
    if (!size) {
      throw UsageError("AWS_BATCH_JOB_ARRAY_INDEX is set but AWS_BATCH_JOB_ARRAY_SIZE is not");
    }
    return Checked({*id, *size}, "AWS_BATCH_JOB_ARRAY_INDEX");
  }
  return {0, 1};
}

namespace {

// A run resumes only into a folder that a run with the same settings made (or an empty one):
// another seed, config, scene or view count, size, renderer or set of objects would mix two
// datasets in one folder (the old images kept, the record rewritten to claim the new settings).
// Returns "" for an empty folder or the same settings, else a message naming each setting that
// differs, and the config lines that differ.
std::string OtherRun(const std::filesystem::path& out, const nlohmann::ordered_json& manifest,
                     const std::string& resolved_yaml) {
  const auto file = out / "manifest.json";
  if (!std::filesystem::exists(file)) return "";
  nlohmann::json old;
  try {
    old = nlohmann::json::parse(ReadFile(file));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not a JSON manifest ({}); is --out another tool's folder?",
                            file.string(), e.what()));
  }
  std::vector<std::string> differ;
  for (const char* key :
       {"command", "seed", "config_hash", "scenes", "views", "spp", "renderer", "size", "names"}) {
    const auto now = nlohmann::json(manifest[key]);
    if (!old.contains(key) || old[key] != now)
      differ.push_back(fmt::format("{}: {} in the folder, {} now", key,
                                   old.contains(key) ? old[key].dump() : "none", now.dump()));
  }
  if (differ.empty()) return "";
  // The config's lines that differ (config.resolved.yaml holds every value read).
  std::string lines;
  const auto resolved = out / "config.resolved.yaml";
  if (std::filesystem::exists(resolved)) {
    const auto split = [](const std::string& text) {
      std::vector<std::string> v;
      std::istringstream in(text);
      for (std::string l; std::getline(in, l);) v.push_back(l);
      return v;
    };
    const auto before = split(ReadFile(resolved)), after = split(resolved_yaml);
    int shown = 0;
    for (std::size_t i = 0; i < std::max(before.size(), after.size()) && shown < 8; ++i) {
      const std::string a = i < before.size() ? before[i] : "",
                        b = i < after.size() ? after[i] : "";
      if (a != b) {
        lines += fmt::format("\n  config line {}: '{}' in the folder, '{}' now", i + 1, a, b);
        ++shown;
      }
    }
  }
  return fmt::format("{}: made by a run with other settings. Differing: {}{}", out.string(),
                     fmt::join(differ, "; "), lines);
}

// The run record (manifest.json, the same bytes from every shard) and the resolved config. A
// folder of a run with other settings is an error, or is emptied first (restart_if_changed).
void StartRun(const ProjectConfig& config, const render::RenderSetup& setup,
              const GenerateOptions& options, const std::vector<std::string>& names) {
  scene::DatasetManifest run_record;
  run_record.version = kVersion;
  run_record.seed = config.seed;
  run_record.config_hash = config.hash;
  run_record.scenes = options.scenes;
  run_record.views = setup.render.views;
  run_record.spp = setup.render.spp;
  run_record.renderer = setup.render.renderer;
  run_record.width = options.render.width;  // 0: the config's
  run_record.height = options.render.height;
  run_record.names = names;
  const std::string manifest_text = scene::ManifestToJson(run_record);
  const auto manifest = nlohmann::ordered_json::parse(manifest_text);
  if (const std::string other = OtherRun(options.out, manifest, config.resolved_yaml);
      !other.empty()) {
    if (!options.restart_if_changed)
      throw Error(other +
                  "\nResuming would mix two datasets: use another --out, or the folder's own "
                  "settings (its config.resolved.yaml).");
    log::Warn("{}\ngenerate: the settings changed: the dataset is made again", other);
    std::filesystem::remove_all(options.out);
    std::filesystem::create_directories(options.out);
  }
  WriteFileAtomic(options.out / "config.resolved.yaml", config.resolved_yaml);
  WriteFileAtomic(options.out / "manifest.json", manifest_text);
}

// Each object's class by BOP obj_id (its index + 1). Classes come first (ReadSceneSpec); a
// distractor maps to no class (-1: not labelled).
std::map<int, int> ClassOfObjId(std::size_t classes, std::size_t objects) {
  std::map<int, int> class_of_obj_id;
  for (std::size_t i = 0; i < objects; ++i)
    class_of_obj_id[static_cast<int>(i) + 1] = i < classes ? static_cast<int>(i) : -1;
  return class_of_obj_id;
}

}  // namespace

GenerateSummary RunGenerate(const ProjectConfig& config, const GenerateOptions& options) {
  if (options.scenes < 1) throw UsageError("--scenes must be at least 1");
  const auto t_start = Clock::now();
  GenerateSummary summary;
  const auto objects = scene::LoadObjects(config.scene);
  const std::vector<std::string> names = scene::ClassNames(config.scene.objects);
  std::vector<const Mesh*> meshes;
  for (const auto& o : objects) meshes.push_back(&o.mesh);
  const physics_drop::Dropper dropper(objects, config.scene.room, config.drop);
  const render::RenderSetup setup = WithOverrides(config.render, options.render);
  const auto looks = render::LoadObjectLooks(objects);
  BopSceneRenderer renderer(setup, meshes, render::LookPointers(looks));
  const int views = setup.render.views;
  StartRun(config, setup, options, names);

  train_export::LabelConfig label_config = config.dataset;
  label_config.names = names;
  const std::map<int, int> class_of_obj_id = ClassOfObjId(names.size(), objects.size());
  std::vector<int> mine;
  for (int s = options.shard.index; s < options.scenes; s += options.shard.count) mine.push_back(s);
  const bool tty = options.progress && ::isatty(2);
  // The drop of a scene (read back when its file exists with the same config). A thread of its
  // own runs the next scene's while this one renders and is labelled: measured, that takes most
  // of the drops off the wall clock (docs/dataset.md). Each scene's drop depends on its index
  // alone, so the bytes are the same as one after the other.
  const auto drop = [&](int scene_index) {
    const auto t0 = Clock::now();
    const auto scene_file = options.out / "scenes" / SceneFileName(scene_index);
    std::optional<scene::SceneRecord> record = ReadFinishedScene(scene_file, config.hash);
    if (!record) {
      record = DropScene(config, dropper, scene_index);
      WriteFileAtomic(scene_file, scene::SceneToJson(*record));
    }
    return std::make_pair(std::move(*record), SecondsSince(t0));
  };
  // The scenes left to make: a scene with its meta file is done.
  std::vector<int> todo;
  for (int scene_index : mine)
    if (!std::filesystem::exists(train_export::MetaFile(options.out, scene_index)))
      todo.push_back(scene_index);
  summary.scenes_skipped = static_cast<int>(mine.size() - todo.size());
  int done = summary.scenes_skipped;
  std::future<std::pair<scene::SceneRecord, double>> next_drop;
  for (std::size_t i = 0; i < todo.size(); ++i) {
    const int scene_index = todo[i];
    auto t0 = Clock::now();
    auto [record, drop_s] = i == 0 ? drop(scene_index) : next_drop.get();
    summary.physics_wait_s += SecondsSince(t0);
    summary.physics_s += drop_s;
    if (i + 1 < todo.size()) next_drop = std::async(std::launch::async, drop, todo[i + 1]);
    // Render (a scene folder with scene_gt_info.json is complete).
    const auto bop_dir = options.out / "bop" / SceneFolderName(scene_index);
    RenderRunSummary rs;
    if (!std::filesystem::exists(bop_dir / train_export::bop::kGtInfoFile)) {
      try {
        renderer.Render(record, bop_dir, &rs);
      } catch (const Error& e) {
        throw Error(fmt::format("scene {}: {}", scene_index, e.what()));
      }
    }
    summary.render += rs.times;
    // Labels, then the meta file that marks the scene as done.
    t0 = Clock::now();
    const std::string split = train_export::IsValScene(config.seed, scene_index, options.scenes,
                                                       config.dataset.val_fraction)
                                  ? "val"
                                  : "train";
    const auto labels = train_export::ConvertBopScene(bop_dir, scene_index, split, class_of_obj_id,
                                                      label_config, options.out, &meshes);
    summary.annotate_s += SecondsSince(t0);
    summary.images += labels.images;
    ++summary.scenes_done;
    ++done;
    if (tty) {
      const double elapsed = SecondsSince(t_start);
      const double rate = summary.images / std::max(1e-9, elapsed);
      const int left = static_cast<int>(mine.size()) - done;
      std::fprintf(stderr, "\rgenerate: %d/%zu scenes, %d images, %.2f images/s, ETA %.0f s   ",
                   done, mine.size(), summary.images, rate, rate > 0 ? left * views / rate : 0.0);
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  summary.total_s = SecondsSince(t_start);
  log::Info(
      "generate: shard {}/{}: {} scene(s) made, {} already done, {} images in {:.1f} s "
      "(physics {:.1f} s, {:.1f} s of it waited for, render {:.1f} s, denoise {:.1f} s, masks "
      "{:.1f} s, annotate {:.1f} s, encode {:.1f} s)",
      options.shard.index, options.shard.count, summary.scenes_done, summary.scenes_skipped,
      summary.images, summary.total_s, summary.physics_s, summary.physics_wait_s,
      summary.render.render + summary.render.cameras + summary.render.setup, summary.render.denoise,
      summary.render.masks, summary.annotate_s, summary.render.encode);
  if (options.finalize && options.shard.count == 1) {
    train_export::Finalize(options.out, names, options.scenes);
    summary.finalized = true;
  }
  return summary;
}

train_export::FinalizeSummary FinalizeGenerated(const std::filesystem::path& out) {
  const auto file = out / "manifest.json";
  if (!std::filesystem::exists(file))
    throw Error(fmt::format("{}: missing: not a folder `generate` wrote", file.string()));
  const scene::DatasetManifest m = scene::ManifestFromJson(ReadFile(file), file.string());
  return train_export::Finalize(out, m.names, m.scenes);
}

}  // namespace cad2skill::dataset
