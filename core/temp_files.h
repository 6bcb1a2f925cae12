// The temporaries our atomic writers leave when a run is killed: `NAME.EXT.tmp-PID` (core/io.h's
// WriteFileAtomic, the trainer's checkpoints and exports) or `NAME.EXT.tmp-link` (the dataset's
// symlink swaps), EXT one of the kinds of file we write.
// Cleaning a folder deletes these only, never a user's file that merely contains ".tmp-".
#pragma once

#include <filesystem>

namespace cad2skill {

bool IsOurTemporary(const std::filesystem::path& file);

}  // namespace cad2skill
