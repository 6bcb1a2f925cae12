// The temporaries our atomic writers leave when a run is killed: `NAME.EXT.tmp-PID` (core/io.h's
// WriteFileAtomic, the trainer's checkpoints and exports) or `NAME.EXT.tmp-link` (the dataset's
// symlink swaps), EXT one of the kinds of file we write, or `NAME.tmp-PID.avi` (detect's overlay
// videos: the video writer wants the extension last).
// Cleaning a folder deletes these only, never a user's file that merely contains ".tmp-".
#pragma once

#include <filesystem>

namespace cad2skill {

bool IsOurTemporary(const std::filesystem::path& file);

// A temporary being written, for a clean stop: while a guard lives, the stop handler removes its
// file. At most 64 at once (more are written unguarded; a kill then leaves them to the next
// clean-up, as a SIGKILL does).
class TemporaryGuard {
 public:
  explicit TemporaryGuard(const std::filesystem::path& tmp);
  ~TemporaryGuard();
  TemporaryGuard(const TemporaryGuard&) = delete;
  TemporaryGuard& operator=(const TemporaryGuard&) = delete;

 private:
  int slot_ = -1;
};

// SIGINT and SIGTERM stop the run cleanly: the guarded temporaries are removed, stderr says which
// signal stopped it and that the finished outputs are kept (running the same command again
// resumes), and the process exits with 128 + the signal (130, 143).
void InstallStopHandlers();

}  // namespace cad2skill
