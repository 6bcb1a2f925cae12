// SHA-256 (FIPS 180-4) of bytes and files: the checksums the shipped model manifests carry.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace cad2skill {

// Lower-case hex digest of `bytes`.
std::string Sha256Hex(std::string_view bytes);

// Lower-case hex digest of a file's bytes; throws Error naming the file when it cannot be read.
std::string Sha256File(const std::filesystem::path& path);

}  // namespace cad2skill
