// Surface materials: a constant colour, a procedural family evaluated at the surface's 2D
// coordinates (noise, wood, tiles, plaster, concrete, fabric, checker), or a PBR texture set in
// the ambientCG / cc_textures layout.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/image.h"
#include "core/rng.h"
#include "render/bsdf.h"

namespace cad2skill::render {

enum class Pattern {
  kConstant,
  kNoise,
  kWood,
  kTiles,
  kPlaster,
  kConcrete,
  kFabric,
  kChecker,
  kTexture
};

// Names as in configs: "noise", "wood", ...; throws Error on an unknown name.
Pattern ParsePattern(const std::string& name);
const char* PatternName(Pattern p);
const std::vector<std::string>& ProceduralFamilyNames();

// An ambientCG asset: <Asset>_Color, _Roughness, _NormalGL and optionally _Metalness, as linear
// floats (colour converted from sRGB).
struct TextureSet {
  std::string name;
  Image<float> color;      // 3 channels, linear
  Image<float> roughness;  // 1 channel
  Image<float> normal;     // 3 channels in [-1, 1], OpenGL convention (y up); may be empty
  Image<float> metalness;  // 1 channel; may be empty
};

// Lists the usable assets of a folder: sub-folders with _Color, _Roughness and _NormalGL images
// (jpg or png) and no _Opacity map. Throws Error when the folder is missing or has none.
std::vector<std::filesystem::path> FindTextureAssets(const std::filesystem::path& folder);
// Loads one asset; throws Error naming the file that is missing or cannot be decoded.
TextureSet LoadTextureSet(const std::filesystem::path& asset_folder);

struct SurfaceMaterial {
  Pattern pattern = Pattern::kConstant;
  Eigen::Vector3f color_a{0.7f, 0.7f, 0.7f};
  Eigen::Vector3f color_b{0.3f, 0.3f, 0.3f};
  float scale_m = 0.2f;  // feature size of the pattern
  float roughness_a = 0.5f;
  float roughness_b = 0.8f;
  float bump = 0.0f;  // strength of the pattern's normal perturbation
  float metallic = 0.0f;
  float specular = 0.5f;
  float seed = 0.0f;                    // offsets the pattern
  const TextureSet* texture = nullptr;  // with Pattern::kTexture
};

// The BSDF parameters and the perturbed normal in the tangent frame ((0,0,1) when flat) at
// surface coordinates `uv` (metres).
struct SurfacePoint {
  BsdfParams bsdf;
  Eigen::Vector3f normal_tangent{0, 0, 1};
};
SurfacePoint Evaluate(const SurfaceMaterial& m, const Eigen::Vector2f& uv);

// A random room material of a procedural family (random colours, scale and roughness).
SurfaceMaterial RandomProcedural(Pattern family, Rng& rng);

}  // namespace cad2skill::render
