// CAD import: mesh formats through assimp, STEP and IGES through OpenCASCADE, all into one Mesh
// in metres.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "core/mesh.h"

namespace cad2skill::assets {

enum class Unit { kMillimetre, kCentimetre, kMetre, kInch };

// "mm", "cm", "m" or "in"; throws Error otherwise.
Unit ParseUnit(std::string_view name);
std::string_view UnitName(Unit unit);
double MetresPerUnit(Unit unit);

struct LoadOptions {
  // Units of the file's coordinates. STEP and IGES files declare their own units, which
  // OpenCASCADE converts; for them this is ignored.
  Unit unit = Unit::kMillimetre;
  // Move the bounding-box centre to the origin.
  bool recenter = false;
  // STEP/IGES tessellation: maximum chord deviation (metres) and angular deflection (radians).
  double linear_deflection_m = 1e-4;
  double angular_deflection_rad = 0.2;
  // The third-party import (assimp, OpenCASCADE) runs in a child process and is stopped after
  // this long (import_guard.h).
  double import_timeout_s = 300;
};

struct LoadReport {
  std::string format;             // "obj", "stl", "step", ...
  std::size_t source_meshes = 0;  // meshes (or faces, for STEP) merged into one
  std::size_t degenerate_removed = 0;
  std::size_t boundary_edges = 0;  // after welding; 0 for a closed mesh
};

// File extensions LoadMesh reads, lower case with the dot.
const std::vector<std::string>& SupportedExtensions();

// Loads every mesh of a file, merged into one object in metres (scene-graph transforms baked in),
// keeping per-vertex normals and UVs where the file has them. Degenerate triangles are dropped
// and counted; an open mesh gets a warning. Throws Error naming the file when it is missing,
// unreadable, of an unsupported format, has no triangles or non-finite coordinates, when its
// PLY header does not match its body, or when the importer crashes or runs past
// `import_timeout_s` (it runs in a child process).
Mesh LoadMesh(const std::filesystem::path& file, const LoadOptions& options,
              LoadReport* report = nullptr);

}  // namespace cad2skill::assets
