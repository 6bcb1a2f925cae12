#include "dataset/drop_scenes.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/rng.h"
#include "physics_drop/drop.h"
#include "scene/scene_record.h"

namespace cad2skill::dataset {

std::string SceneFileName(int index) { return fmt::format("scene_{:04d}.json", index); }

scene::SceneRecord DropScene(const ProjectConfig& config, const physics_drop::Dropper& dropper,
                             int index) {
  Rng rng(DeriveSeed(config.seed, RngStream::kDrop, {static_cast<std::uint64_t>(index)}));
  const std::vector<int> instances = physics_drop::SampleInstances(config.scene.objects, rng);
  physics_drop::DropResult result = dropper.Drop(instances, rng);
  scene::SceneRecord record;
  record.index = index;
  record.seed = config.seed;
  record.config_hash = config.hash;
  record.room = config.scene.room;
  record.objects = config.scene.objects;
  for (auto& o : record.objects) o.mesh = std::filesystem::absolute(o.mesh);
  record.instances = std::move(result.instances);
  record.diagnostics = result.diagnostics;
  return record;
}

std::optional<scene::SceneRecord> ReadFinishedScene(const std::filesystem::path& file,
                                                    const std::string& config_hash) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return std::nullopt;
  try {
    scene::SceneRecord record = scene::ReadSceneFile(file);
    if (record.config_hash == config_hash) return record;
  } catch (const Error&) {
  }
  return std::nullopt;
}

DropRunSummary RunDrop(const ProjectConfig& config, const DropRunOptions& options) {
  if (options.scenes < 0 || options.first_scene < 0) {
    throw UsageError(fmt::format("--scenes ({}) and --first-scene ({}) must be non-negative",
                                 options.scenes, options.first_scene));
  }
  if (config.scene.objects.empty()) throw Error(config.source + ": no objects to drop");
  const auto objects = scene::LoadObjects(config.scene);
  const physics_drop::Dropper dropper(objects, config.scene.room, config.drop);
  WriteRunRecord(config, options.out, "drop");

  DropRunSummary summary;
  std::mutex mutex;
  std::atomic<int> next{0};
  std::exception_ptr failure;
  const auto worker = [&] {
    for (;;) {
      const int k = next.fetch_add(1);
      if (k >= options.scenes) return;
      {
        std::lock_guard lock(mutex);
        if (failure) return;
      }
      const int index = options.first_scene + k;
      const auto file = options.out / SceneFileName(index);
      try {
        if (ReadFinishedScene(file, config.hash)) {
          std::lock_guard lock(mutex);
          ++summary.skipped;
          continue;
        }
        const scene::SceneRecord record = DropScene(config, dropper, index);
        WriteFileAtomic(file, scene::SceneToJson(record));
        std::lock_guard lock(mutex);
        ++summary.written;
        if (!record.diagnostics.all_at_rest) summary.not_at_rest.push_back(index);
        summary.simulated_s += record.diagnostics.simulated_time_s;
        summary.max_penetration_m =
            std::max(summary.max_penetration_m, record.diagnostics.max_penetration_m);
        log::Debug("scene {}: {} instances, {:.2f} s simulated, at rest: {}, penetration {:.2f} mm",
                   index, record.instances.size(), record.diagnostics.simulated_time_s,
                   record.diagnostics.all_at_rest, 1000 * record.diagnostics.max_penetration_m);
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!failure) failure = std::current_exception();
        return;
      }
    }
  };
  const int jobs = std::max(1, std::min(options.jobs, options.scenes));
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
  std::sort(summary.not_at_rest.begin(), summary.not_at_rest.end());
  log::Info(
      "drop: {} scene(s) written ({:.2f} s simulated on average), {} already done, {} not at "
      "rest, deepest penetration {:.2f} mm -> {}",
      summary.written, summary.written ? summary.simulated_s / summary.written : 0.0,
      summary.skipped, summary.not_at_rest.size(), 1000 * summary.max_penetration_m,
      options.out.string());
  if (!summary.not_at_rest.empty()) {
    std::string list;
    for (std::size_t i = 0; i < summary.not_at_rest.size() && i < 20; ++i)
      list += (i ? ", " : "") + std::to_string(summary.not_at_rest[i]);
    if (summary.not_at_rest.size() > 20) list += ", ...";
    log::Warn(
        "drop: {} scene(s) reached drop.max_time_s ({} s) with a body still moving (scene {}); "
        "they keep the poses of that moment (--log-level debug names the bodies)",
        summary.not_at_rest.size(), config.drop.max_time_s, list);
  }
  return summary;
}

}  // namespace cad2skill::dataset
