#include "render/material.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "core/color.h"
#include "core/error.h"
#include "core/image_check.h"

namespace cad2skill::render {
namespace {

std::uint32_t Hash(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^
                    static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return h;
}

float Lattice(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  return static_cast<float>(Hash(x, y, seed) & 0xffffff) / static_cast<float>(0xffffff);
}

// Value noise in [0, 1] with smooth interpolation.
float ValueNoise(float x, float y, std::uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float a = Lattice(ix, iy, seed), b = Lattice(ix + 1, iy, seed);
  const float c = Lattice(ix, iy + 1, seed), d = Lattice(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

float Fbm(float x, float y, int octaves, std::uint32_t seed) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise(x, y, seed + static_cast<std::uint32_t>(o) * 101u);
    norm += amp;
    x *= 2.03f;
    y *= 2.03f;
    amp *= 0.5f;
  }
  return sum / norm;
}

// Scalar pattern value t in [0, 1] (mixes color_a to color_b) and a height for bump mapping.
// The AVX2 clone rounds down in one instruction (SSE4.1's roundss) where the baseline takes a
// sequence of conversions: the same values (no fused multiply-adds in either).
[[gnu::target_clones("avx2", "default")]] float PatternValue(const SurfaceMaterial& m, float u,
                                                             float v) {
  const auto seed = static_cast<std::uint32_t>(m.seed * 1000.f);
  const float x = u / m.scale_m, y = v / m.scale_m;
  switch (m.pattern) {
    case Pattern::kConstant:
    case Pattern::kTexture:
      return 0.f;
    case Pattern::kNoise:
      return Fbm(x, y, 5, seed);
    case Pattern::kWood: {
      const float r = std::sqrt(x * x * 0.05f + (y + 50) * (y + 50)) * 4.f +
                      3.f * Fbm(x * 0.5f, y * 4.f, 3, seed);
      return 0.5f + 0.5f * std::sin(r);
    }
    case Pattern::kTiles: {
      const float fx = x - std::floor(x), fy = y - std::floor(y);
      const float grout = 0.04f;
      const bool line = fx < grout || fy < grout;
      const float tile_tone =
          Lattice(static_cast<int>(std::floor(x)), static_cast<int>(std::floor(y)), seed) * 0.25f;
      return line ? 1.f : tile_tone;
    }
    case Pattern::kPlaster:
      return 0.5f * Fbm(x * 2.f, y * 2.f, 6, seed) + 0.25f;
    case Pattern::kConcrete: {
      const float base = Fbm(x, y, 4, seed);
      const float speck = Fbm(x * 24.f, y * 24.f, 2, seed + 7u) > 0.78f ? 0.35f : 0.f;
      return std::clamp(base * 0.8f + speck, 0.f, 1.f);
    }
    case Pattern::kFabric: {
      const float wx = 0.5f + 0.5f * std::sin(x * 40.f), wy = 0.5f + 0.5f * std::sin(y * 40.f);
      const bool over = (static_cast<int>(std::floor(x * 40.f / 3.14159f)) +
                         static_cast<int>(std::floor(y * 40.f / 3.14159f))) %
                            2 ==
                        0;
      return 0.7f * (over ? wx : wy) + 0.3f * Fbm(x * 3.f, y * 3.f, 2, seed);
    }
    case Pattern::kChecker: {
      const int cx = static_cast<int>(std::floor(x)), cy = static_cast<int>(std::floor(y));
      return ((cx + cy) & 1) ? 1.f : 0.f;
    }
  }
  return 0.f;
}

Eigen::Vector3f Bilinear(const Image<float>& img, float u, float v) {
  // Tiled: u, v in texture repeats.
  const float x = (u - std::floor(u)) * img.width() - 0.5f;
  const float y = (1.f - (v - std::floor(v))) * img.height() - 0.5f;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float tx = x - x0, ty = y - y0;
  const auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
  Eigen::Vector3f out = Eigen::Vector3f::Zero();
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      const float w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty);
      const int px = wrap(x0 + dx, img.width()), py = wrap(y0 + dy, img.height());
      for (int c = 0; c < std::min(3, img.channels()); ++c) out[c] += w * img.at(px, py, c);
    }
  }
  if (img.channels() == 1) out.y() = out.z() = out.x();
  return out;
}

Image<float> ReadImage(const std::filesystem::path& file, int channels, bool srgb) {
  CheckImageFile(file);
  const cv::Mat m =
      cv::imread(file.string(), channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  if (m.empty()) throw Error(fmt::format("{}: cannot decode image", file.string()));
  Image<float> img(m.cols, m.rows, channels);
  const double scale = m.depth() == CV_16U ? 1.0 / 65535.0 : 1.0 / 255.0;
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) {
      for (int c = 0; c < channels; ++c) {
        const int src_c = channels == 1 ? 0 : 2 - c;  // OpenCV is BGR
        double v = m.depth() == CV_16U ? m.ptr<std::uint16_t>(y)[x * channels + src_c]
                                       : m.ptr<std::uint8_t>(y)[x * channels + src_c];
        v *= scale;
        if (srgb) v = v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
        img.at(x, y, c) = static_cast<float>(v);
      }
    }
  }
  return img;
}

std::filesystem::path FindMap(const std::filesystem::path& folder, const std::string& suffix) {
  const std::string asset = folder.filename().string();
  for (const char* ext : {".jpg", ".png", ".jpeg"}) {
    const auto p = folder / (asset + "_" + suffix + ext);
    if (std::filesystem::exists(p)) return p;
  }
  return {};
}

}  // namespace

Pattern ParsePattern(const std::string& name) {
  static const std::pair<const char*, Pattern> kNames[] = {
      {"noise", Pattern::kNoise},       {"wood", Pattern::kWood},
      {"tiles", Pattern::kTiles},       {"plaster", Pattern::kPlaster},
      {"concrete", Pattern::kConcrete}, {"fabric", Pattern::kFabric},
      {"checker", Pattern::kChecker}};
  for (const auto& [n, p] : kNames) {
    if (name == n) return p;
  }
  throw Error(
      fmt::format("unknown material family '{}' (valid: noise, wood, tiles, plaster, "
                  "concrete, fabric, checker)",
                  name));
}

const char* PatternName(Pattern p) {
  switch (p) {
    case Pattern::kConstant:
      return "constant";
    case Pattern::kNoise:
      return "noise";
    case Pattern::kWood:
      return "wood";
    case Pattern::kTiles:
      return "tiles";
    case Pattern::kPlaster:
      return "plaster";
    case Pattern::kConcrete:
      return "concrete";
    case Pattern::kFabric:
      return "fabric";
    case Pattern::kChecker:
      return "checker";
    case Pattern::kTexture:
      return "texture";
  }
  return "?";
}

const std::vector<std::string>& ProceduralFamilyNames() {
  static const std::vector<std::string> kFamilies = {"noise",    "wood",   "tiles",  "plaster",
                                                     "concrete", "fabric", "checker"};
  return kFamilies;
}

std::vector<std::filesystem::path> FindTextureAssets(const std::filesystem::path& folder) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    throw Error(fmt::format("{}: texture folder not found", folder.string()));
  }
  std::vector<std::filesystem::path> assets;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (!entry.is_directory()) continue;
    const auto& p = entry.path();
    if (FindMap(p, "Color").empty() || FindMap(p, "Roughness").empty() ||
        FindMap(p, "NormalGL").empty()) {
      continue;
    }
    if (!FindMap(p, "Opacity").empty()) continue;  // cut-outs make no wall
    assets.push_back(p);
  }
  std::sort(assets.begin(), assets.end());
  if (assets.empty()) {
    throw Error(fmt::format(
        "{}: no usable texture assets (each needs <Asset>/<Asset>_Color, _Roughness and _NormalGL "
        "images and no _Opacity map)",
        folder.string()));
  }
  return assets;
}

TextureSet LoadTextureSet(const std::filesystem::path& asset) {
  TextureSet t;
  t.name = asset.filename().string();
  t.color = ReadImage(FindMap(asset, "Color"), 3, true);
  t.roughness = ReadImage(FindMap(asset, "Roughness"), 1, false);
  Image<float> n = ReadImage(FindMap(asset, "NormalGL"), 3, false);
  for (std::size_t i = 0; i < n.size(); ++i) n.data()[i] = n.data()[i] * 2.f - 1.f;
  t.normal = std::move(n);
  if (const auto metal = FindMap(asset, "Metalness"); !metal.empty()) {
    t.metalness = ReadImage(metal, 1, false);
  }
  return t;
}

SurfacePoint Evaluate(const SurfaceMaterial& m, const Eigen::Vector2f& uv) {
  SurfacePoint sp;
  sp.bsdf.metallic = m.metallic;
  sp.bsdf.specular = m.specular;
  if (m.pattern == Pattern::kConstant) {
    sp.bsdf.base_color = m.color_a;
    sp.bsdf.roughness = m.roughness_a;
    return sp;
  }
  if (m.pattern == Pattern::kTexture && m.texture) {
    const float u = uv.x() / m.scale_m, v = uv.y() / m.scale_m;
    sp.bsdf.base_color = Bilinear(m.texture->color, u, v);
    sp.bsdf.roughness = std::clamp(Bilinear(m.texture->roughness, u, v).x(), 0.f, 1.f);
    if (!m.texture->metalness.empty()) {
      sp.bsdf.metallic = std::clamp(Bilinear(m.texture->metalness, u, v).x(), 0.f, 1.f);
    }
    if (!m.texture->normal.empty()) {
      const Eigen::Vector3f n = Bilinear(m.texture->normal, u, v);
      if (n.z() > 1e-3f) sp.normal_tangent = n.normalized();
    }
    return sp;
  }
  const float t = PatternValue(m, uv.x(), uv.y());
  sp.bsdf.base_color = m.color_a + (m.color_b - m.color_a) * t;
  sp.bsdf.roughness = m.roughness_a + (m.roughness_b - m.roughness_a) * t;
  if (m.bump > 0) {
    const float e = 0.002f;
    const float tx = PatternValue(m, uv.x() + e, uv.y()) - t;
    const float ty = PatternValue(m, uv.x(), uv.y() + e) - t;
    sp.normal_tangent =
        Eigen::Vector3f(-m.bump * tx / e * 0.002f, -m.bump * ty / e * 0.002f, 1.f).normalized();
  }
  return sp;
}

Eigen::Vector3f ApplyJitter(const LookJitter& j, const Eigen::Vector3f& rgb) {
  if (j.hue_shift == 0 && j.saturation_scale == 1 && j.value_scale == 1) return rgb;
  // HSV as core/color.h (the rasterizer's shader does the same arithmetic in float).
  const Eigen::Vector3d hsv = RgbToHsv(rgb.cast<double>());
  return HsvToRgb(hsv.x() + j.hue_shift, std::clamp(hsv.y() * j.saturation_scale, 0.0, 1.0),
                  std::clamp(hsv.z() * j.value_scale, 0.0, 1.0))
      .cast<float>();
}

float PartAlpha(const PartMaterial& p, const Eigen::Vector2f& uv) {
  if (p.alpha_cutoff < 0) return 1.f;
  float alpha = p.opacity;
  if (p.base_color_map) alpha *= p.base_color_map->SampleLevel(uv, 0).w();
  if (p.opacity_map) {
    const Eigen::Vector4f o = p.opacity_map->SampleLevel(uv, 0);
    alpha *= p.opacity_map->channels() == 4 ? o.w() : o.x();
  }
  return alpha;
}

SurfacePoint EvaluatePart(const SurfaceMaterial& m, std::uint32_t part, const Eigen::Vector2f& uv,
                          float footprint_uv) {
  const PartMaterial& pm = m.look->parts[part < m.look->parts.size() ? part : 0];
  SurfacePoint sp;
  sp.bsdf.specular = m.specular;
  Eigen::Vector3f base = pm.base_color;
  if (pm.base_color_map)
    base = base.cwiseProduct(pm.base_color_map->Sample(uv, footprint_uv).head<3>());
  float roughness = pm.roughness, metallic = pm.metallic;
  if (pm.metallic_roughness_map) {
    const Eigen::Vector4f mr = pm.metallic_roughness_map->Sample(uv, footprint_uv);
    roughness *= mr.y();
    metallic *= mr.z();
  }
  if (pm.roughness_map) roughness *= pm.roughness_map->Sample(uv, footprint_uv).x();
  if (pm.metallic_map) metallic *= pm.metallic_map->Sample(uv, footprint_uv).x();
  sp.bsdf.base_color = ApplyJitter(m.jitter, base.cwiseMax(0.f).cwiseMin(1.f));
  sp.bsdf.roughness = std::clamp(roughness * m.jitter.roughness_scale, 0.f, 1.f);
  sp.bsdf.metallic = std::clamp(metallic + m.jitter.metallic_offset, 0.f, 1.f);
  if (pm.normal_map) {
    const Eigen::Vector3f n =
        2.f * pm.normal_map->Sample(uv, footprint_uv).head<3>() - Eigen::Vector3f::Ones();
    if (n.z() > 1e-3f) sp.normal_tangent = n.normalized();
  }
  sp.emission = pm.emissive;
  if (pm.emissive_map)
    sp.emission = sp.emission.cwiseProduct(pm.emissive_map->Sample(uv, footprint_uv).head<3>());
  return sp;
}

SurfaceMaterial RandomProcedural(Pattern family, Rng& rng) {
  SurfaceMaterial m;
  m.pattern = family;
  const auto color = [&](double lo, double hi) {
    return Eigen::Vector3f(static_cast<float>(rng.Uniform(lo, hi)),
                           static_cast<float>(rng.Uniform(lo, hi)),
                           static_cast<float>(rng.Uniform(lo, hi)));
  };
  m.color_a = color(0.05, 0.9);
  // The second colour is a darker or lighter variant of the first, so patterns read as one
  // material.
  const float k = static_cast<float>(rng.Uniform(0.3, 1.6));
  m.color_b = (m.color_a * k + color(0.0, 0.15)).cwiseMin(0.95f);
  m.scale_m = static_cast<float>(rng.Uniform(0.05, 0.6));
  m.roughness_a = static_cast<float>(rng.Uniform(0.3, 1.0));
  m.roughness_b = static_cast<float>(rng.Uniform(0.3, 1.0));
  m.specular = static_cast<float>(rng.Uniform(0.0, 1.0));
  m.bump = family == Pattern::kTiles || family == Pattern::kFabric || family == Pattern::kConcrete
               ? static_cast<float>(rng.Uniform(0.2, 1.0))
               : 0.f;
  m.seed = static_cast<float>(rng.Uniform(0, 1000));
  return m;
}

}  // namespace cad2skill::render
