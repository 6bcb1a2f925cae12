// CAD import: mesh formats through assimp, STEP and IGES through OpenCASCADE, all into one Mesh
// in metres.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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

// A texture a material names: its role, the path as the file gives it (relative to the file's
// folder, or "*N" for one embedded in the file), and whether it is there.
struct TextureRef {
  std::string
      kind;  // base_color, normal, metallic_roughness, metallic, roughness, opacity, emissive
  std::string path;
  bool embedded = false;
  bool found = false;  // embedded, or a file at the path
  // An embedded texture's bytes as the file holds them: an image file (PNG, JPEG, ...) when
  // `embedded_height` is 0, else embedded_width x embedded_height texels of B, G, R, A bytes.
  std::vector<std::uint8_t> embedded_data;
  int embedded_width = 0, embedded_height = 0;
};

// A material of the file as the importer reads it: glTF's PBR values where the file has them,
// else the classic ones (diffuse colour, dissolve). Listed by `mesh-info`; rendered by both
// renderers when the object's look is the file's (render/object_look.h, docs/cad-import.md).
struct MaterialInfo {
  std::string name;
  std::array<double, 4> base_color{1, 1, 1, 1};  // RGBA as the file gives it
  std::optional<double> metallic, roughness;
  std::array<double, 3> emissive{0, 0, 0};
  double opacity = 1;
  // glTF's alphaMode (OPAQUE, MASK or BLEND) and alphaCutoff; empty for other formats.
  std::string alpha_mode;
  double alpha_cutoff = 0.5;
  std::vector<TextureRef> textures;
  std::size_t triangles = 0;  // triangles of the loaded mesh that use it
  // Whether it is the importer's stand-in for a file without materials (STL, PLY, an OBJ
  // without its MTL file).
  bool importer_default = false;
};

struct LoadReport {
  std::string format;             // "obj", "stl", "step", ...
  std::size_t source_meshes = 0;  // meshes (or faces, for STEP) merged into one
  std::size_t degenerate_removed = 0;
  std::size_t boundary_edges = 0;  // after welding; 0 for a closed mesh
  // Those the triangles use: none for STEP and IGES; formats without materials (STL, PLY) give
  // the importer's default one.
  std::vector<MaterialInfo> materials;
};

// File extensions LoadMesh reads, lower case with the dot.
const std::vector<std::string>& SupportedExtensions();

// Loads every mesh of a file, merged into one object in metres (scene-graph transforms baked in),
// keeping per-vertex normals and UVs where the file has them (parts without UVs of a file with
// UVs get (0, 0)) and each triangle's material (Mesh::triangle_materials, an index into
// `report->materials`). Degenerate triangles are dropped
// and counted; an open mesh gets a warning. Throws Error naming the file when it is missing,
// unreadable, of an unsupported format, has no triangles or non-finite coordinates, when its
// PLY header does not match its body, or when the importer crashes or runs past
// `import_timeout_s` (it runs in a child process).
Mesh LoadMesh(const std::filesystem::path& file, const LoadOptions& options,
              LoadReport* report = nullptr);

}  // namespace cad2skill::assets
