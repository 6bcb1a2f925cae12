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
#include "render/texture.h"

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

// One material of a mesh file, in glTF's metallic-roughness model (OBJ's classic values mapped
// to it: render/object_look.h). Every factor multiplies its texture where there is one.
struct PartMaterial {
  std::string name;
  Eigen::Vector3f base_color{1, 1, 1};  // linear RGB
  float opacity = 1;                    // the factor of the alpha test below
  // Cut-out: where opacity x the base colour map's alpha x the opacity map is below this, the
  // surface is not there (glTF's MASK; BLEND is drawn as a mask at 0.5; an opacity map of other
  // formats at 0.5). Negative: opaque.
  float alpha_cutoff = -1;
  const Texture* opacity_map = nullptr;  // its alpha channel, or its first when it has no alpha
  float metallic = 0, roughness = 0.5f;
  Eigen::Vector3f emissive{0, 0, 0};                // radiance, W / (m^2 sr)
  const Texture* base_color_map = nullptr;          // linear RGB (alpha in the 4th channel)
  const Texture* metallic_roughness_map = nullptr;  // glTF's: roughness in G, metallic in B
  const Texture* metallic_map = nullptr;            // metallic in the first channel
  const Texture* roughness_map = nullptr;           // roughness in the first channel
  // Tangent space, texels t in [0, 1] read as 2 t - 1; y along +v (OpenGL's convention).
  const Texture* normal_map = nullptr;
  const Texture* emissive_map = nullptr;
};

// The alpha-tested opacity of a cut-out material at `uv` (base level); 1 for an opaque one.
float PartAlpha(const PartMaterial& p, const Eigen::Vector2f& uv);

// The look of one mesh file: its materials, indexed by Mesh::triangle_materials, and the
// textures they point to (one copy however many instances use it).
struct ObjectLook {
  std::vector<PartMaterial> parts;
  std::vector<std::unique_ptr<Texture>> textures;
  bool textured() const { return !textures.empty(); }
};

// A per-instance variation of a file's look (materials.file_*): hue turned by `hue_shift`
// sectors (6 a full turn), saturation and value scaled, roughness scaled, `metallic_offset`
// added to metallic (clamped to [0, 1]). Applied after the texture lookups, the same way in both
// renderers.
struct LookJitter {
  float hue_shift = 0, saturation_scale = 1, value_scale = 1;
  float roughness_scale = 1;
  float metallic_offset = 0;
  bool identity() const {
    return hue_shift == 0 && saturation_scale == 1 && value_scale == 1 && roughness_scale == 1 &&
           metallic_offset == 0;
  }
};
Eigen::Vector3f ApplyJitter(const LookJitter& j, const Eigen::Vector3f& rgb);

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
  // The mesh file's materials, per triangle, in place of the fields above (EvaluatePart).
  const ObjectLook* look = nullptr;
  LookJitter jitter;
};

// The BSDF parameters and the perturbed normal in the tangent frame ((0,0,1) when flat) at
// surface coordinates `uv` (metres).
struct SurfacePoint {
  BsdfParams bsdf;
  Eigen::Vector3f normal_tangent{0, 0, 1};
  Eigen::Vector3f emission{0, 0, 0};  // emitted radiance
};
SurfacePoint Evaluate(const SurfaceMaterial& m, const Eigen::Vector2f& uv);

// A mesh file's material `part` of m.look at the mesh's texture coordinates `uv`, filtered over
// `footprint_uv` (Texture::Sample), with m.jitter applied. The normal is in the frame of the
// triangle's UV tangents (x along +u, y along +v). A part out of range is the first one.
SurfacePoint EvaluatePart(const SurfaceMaterial& m, std::uint32_t part, const Eigen::Vector2f& uv,
                          float footprint_uv);

// A random room material of a procedural family (random colours, scale and roughness).
SurfaceMaterial RandomProcedural(Pattern family, Rng& rng);

}  // namespace cad2skill::render
