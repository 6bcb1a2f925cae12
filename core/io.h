// Files written atomically: to a temporary name in the same folder, then renamed, so that a
// killed run never leaves a half-written file under the final name.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace cad2skill {

// Writes `bytes` to `path` through `path.tmp-<pid>` and a rename. Creates parent folders.
// Throws Error naming the path on failure (the temporary file is removed).
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// Reads a whole file; throws Error naming the path when it is missing or unreadable.
std::string ReadFile(const std::filesystem::path& path);

// 64-bit FNV-1a hash as 16 hex digits (config hashes in manifests).
std::string HashHex(std::string_view bytes);

}  // namespace cad2skill
