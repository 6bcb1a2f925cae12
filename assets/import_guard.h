// Guards around third-party mesh parsers (assimp, OpenCASCADE), which can crash or spin on a
// damaged file: what can be checked is checked before the file is handed over (a PLY header and
// its declared counts against the file's size), and the import runs in a child process, so that
// a crash or a time-out becomes an Error naming the file instead of taking the process down.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>

#include "assets/mesh_loader.h"
#include "core/mesh.h"

namespace cad2skill::assets {

// Reads a PLY file's header and checks it: the "ply" magic, a known format, elements with
// counts and properties of known types, an `end_header` line within the first 64 KiB, and a
// body large enough for the declared counts (binary: bytes; ASCII: lines). Throws Error naming
// the file, the line and what is wrong.
void CheckPlyHeader(const std::filesystem::path& file);

struct ImportResult {
  Mesh mesh;
  std::size_t source_meshes = 0;
  std::vector<MaterialInfo> materials;
};

// Runs `import` in a forked child and returns what it made. A child that throws gives an Error
// with its message; one that dies by a signal, exits otherwise or runs past `timeout_s` (then
// killed) gives an Error naming `file` and `importer` ("assimp"). The child writes nothing but
// its result: it must not touch files.
ImportResult ImportInChild(const std::filesystem::path& file, const std::string& importer,
                           double timeout_s, const std::function<ImportResult()>& import);

}  // namespace cad2skill::assets
