// One stage of the pipeline: a folder, a key and a body, run or skipped by the one rule every
// stage follows. STAGE/stage.json records the key when the stage starts and `finished: true`
// with its seconds when it ends, so an interrupted stage runs again and a finished one with the
// same key is kept.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace cad2skill::pipeline {

struct Stage {
  std::string name;
  std::filesystem::path dir;
  std::string key;  // StageKey
  // Resumes the finished part of an interrupted run with the same key (generate's scenes, the
  // demonstration's frames); other stages start from an empty folder.
  bool resumable = false;
  std::function<void()> run;
};

struct StageRecord {
  std::string name;
  std::string status;  // "ran", "skipped" (unchanged), "not run" (outside --from/--until)
  double seconds = 0;  // of the run that made it
};

// One stage's key, the one way every stage is keyed: the code's version, the stage's name, its
// resolved settings (values as read, so comments and formatting do not count), the keys of the
// stages it reads, and the content (SHA-256) of the input files it reads, so a changed mesh
// file re-runs generate. Throws Error naming a missing input file.
std::string StageKey(const std::string& stage, const std::vector<std::string>& settings,
                     const std::vector<std::filesystem::path>& files);

// Finished with its own key.
bool StageDone(const Stage& s);

// The key a stage's stage.json records from its start: "" when it never started.
std::string StartedKey(const Stage& s);

// Which stages a run covers: indices [from, until]; `from_name` is --from as given ("" when not
// given: then an unchanged stage in range is skipped, else every stage from `from` runs).
struct StageRange {
  int from = 0, until = 0;
  std::string from_name;
};

// Stage number `index`: outside the range it is left alone (a stage before --from must be done
// with its key, else an Error names it); in range it is skipped when done with the same key
// (unless --from forces it), else run: from an empty folder, or for a resumable stage from its
// folder when that holds a run with the same key.
StageRecord RunOrSkip(const Stage& s, int index, const StageRange& range);

}  // namespace cad2skill::pipeline
