#include "pipeline/stage.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "core/sha256.h"
#include "core/timer.h"
#include "core/version.h"
#include "pipeline/report.h"

namespace cad2skill::pipeline {
namespace fs = std::filesystem;

namespace {

void WriteStageRecord(const Stage& s, bool finished, double seconds) {
  nlohmann::ordered_json j;
  j["stage"] = s.name;
  j["key"] = s.key;
  j["seconds"] = seconds;
  j["finished"] = finished;
  WriteFileAtomic(s.dir / "stage.json", j.dump(2) + "\n");
}

}  // namespace

std::string StageKey(const std::string& stage, const std::vector<std::string>& settings,
                     const std::vector<fs::path>& files) {
  std::string text = fmt::format("{}|{}", kVersion, stage);
  for (const auto& part : settings) text += fmt::format("|{}", part);
  for (const auto& f : files) {
    if (!fs::is_regular_file(f))
      throw Error(fmt::format("pipeline: {}: input file {} is missing", stage, f.string()));
    text += fmt::format("|{} {}", f.string(), Sha256File(f));
  }
  return HashHex(text);
}

bool StageDone(const Stage& s) {
  const auto j = ReadJsonIfPresent(s.dir / "stage.json");
  return j.is_object() && j.value("key", "") == s.key && j.value("finished", false);
}

std::string StartedKey(const Stage& s) {
  const auto j = ReadJsonIfPresent(s.dir / "stage.json");
  return j.is_object() ? j.value("key", "") : "";
}

StageRecord RunOrSkip(const Stage& s, int index, const StageRange& range) {
  StageRecord rec{s.name, "not run", 0};
  const auto previous = ReadJsonIfPresent(s.dir / "stage.json");
  if (previous.is_object()) rec.seconds = previous.value("seconds", 0.0);
  if (index < range.from || index > range.until) {
    if (index < range.from && !StageDone(s))
      throw Error(fmt::format(
          "pipeline: --from {}: stage '{}' has not run with this config ({}); run it first",
          range.from_name, s.name, (s.dir / "stage.json").string()));
    if (index < range.from) rec.status = "skipped";  // done and unchanged
    return rec;
  }
  // --from STAGE re-runs that stage and the later ones even when unchanged (the settings are
  // in the stage key, the code is not); without it, a stage done with these settings is kept.
  const bool forced = !range.from_name.empty();
  if (StageDone(s) && !forced) {
    rec.status = "skipped";
    log::Info("pipeline: {}: unchanged, skipped", s.name);
    return rec;
  }
  log::Info("pipeline: {} ...", s.name);
  fs::create_directories(s.dir);
  // Stages that cannot resume start from an empty folder, so nothing of an earlier run with
  // other settings (an evaluation against a simulation, plots of other objects) is left.
  // Resumable ones keep finished work only of a run with the same key (stage.json is written
  // with the key when a stage starts): a folder of a run with other inputs, a changed mesh file
  // for one, starts afresh.
  const std::string started = StartedKey(s);
  if (!s.resumable || (!started.empty() && started != s.key)) {
    if (s.resumable) log::Info("pipeline: {}: the inputs changed: made afresh", s.name);
    fs::remove_all(s.dir);
  }
  fs::create_directories(s.dir);
  WriteStageRecord(s, false, 0);
  const auto t0 = SteadyClock::now();
  s.run();
  rec.seconds = SecondsSince(t0);
  rec.status = "ran";
  WriteStageRecord(s, true, rec.seconds);
  log::Info("pipeline: {} done in {:.1f} s", s.name, rec.seconds);
  return rec;
}

}  // namespace cad2skill::pipeline
