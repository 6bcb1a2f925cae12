#include "render/object_look.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/image_check.h"
#include "core/log.h"

namespace cad2skill::render {
namespace {

float SrgbToLinear(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

// Texels from a decoded OpenCV image (1 to 4 channels, BGR order, 8 or 16 bits), rows flipped so
// that row 0 is the image's bottom (v = 0); colour channels converted from sRGB when `srgb`.
Image<float> ToTexels(const cv::Mat& m, bool srgb) {
  const int channels = m.channels();
  Image<float> out(m.cols, m.rows, channels);
  const double scale = m.depth() == CV_16U ? 1.0 / 65535.0 : 1.0 / 255.0;
  // A lookup per 8-bit value keeps the sRGB curve out of the per-texel loop.
  float table[256];
  for (int i = 0; i < 256; ++i) {
    const float v = static_cast<float>(i / 255.0);
    table[i] = srgb ? SrgbToLinear(v) : v;
  }
  for (int y = 0; y < m.rows; ++y) {
    const int row = m.rows - 1 - y;
    for (int x = 0; x < m.cols; ++x) {
      for (int c = 0; c < channels; ++c) {
        // OpenCV's order is B, G, R(, A); ours R, G, B(, A).
        const int src = channels >= 3 && c < 3 ? 2 - c : c;
        const bool colour = srgb && c < 3;
        float v = 0;
        if (m.depth() == CV_16U) {
          v = static_cast<float>(m.ptr<std::uint16_t>(y)[x * channels + src] * scale);
          if (colour) v = SrgbToLinear(v);
        } else {
          const std::uint8_t b = m.ptr<std::uint8_t>(y)[x * channels + src];
          v = colour ? table[b] : static_cast<float>(b * scale);
        }
        out.at(x, row, c) = v;
      }
    }
  }
  return out;
}

cv::Mat Decode(const assets::TextureRef& t, const std::filesystem::path& file,
               std::string* problem) {
  cv::Mat m;
  if (t.embedded) {
    if (t.embedded_height == 0) {
      if (t.embedded_data.empty()) {
        *problem = "is embedded with no data";
        return m;
      }
      m = cv::imdecode(t.embedded_data, cv::IMREAD_UNCHANGED);
      if (m.empty()) *problem = "is embedded and cannot be decoded";
    } else {
      const std::size_t expected =
          std::size_t{4} * static_cast<std::size_t>(t.embedded_width) * t.embedded_height;
      if (t.embedded_data.size() != expected) {
        *problem = fmt::format("is embedded with {} bytes for {}x{} texels", t.embedded_data.size(),
                               t.embedded_width, t.embedded_height);
        return m;
      }
      // assimp's aiTexel is B, G, R, A: OpenCV's order already.
      m = cv::Mat(t.embedded_height, t.embedded_width, CV_8UC4,
                  const_cast<std::uint8_t*>(t.embedded_data.data()))
              .clone();
    }
    return m;
  }
  std::string rel = t.path;
  std::replace(rel.begin(), rel.end(), '\\', '/');
  const std::filesystem::path path = file.parent_path() / rel;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    *problem = fmt::format("is not found (looked for {})", path.string());
    return m;
  }
  try {
    CheckImageFile(path);
  } catch (const Error& e) {
    *problem = fmt::format("cannot be read: {}", e.what());
    return m;
  }
  m = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (m.empty()) *problem = fmt::format("cannot be decoded ({})", path.string());
  return m;
}

Eigen::Vector3f Rgb(const std::array<double, 4>& c) {
  return Eigen::Vector3d(c[0], c[1], c[2]).cast<float>();
}

}  // namespace

bool HasOwnMaterials(const assets::LoadReport& report) {
  return std::any_of(report.materials.begin(), report.materials.end(),
                     [](const assets::MaterialInfo& m) { return !m.importer_default; });
}

ObjectLook LoadObjectLook(const assets::LoadReport& report, const std::filesystem::path& mesh_file,
                          MissingTexture missing) {
  ObjectLook look;
  // One texture per (path, colour or data): a file named by two materials is decoded once.
  std::map<std::pair<std::string, bool>, const Texture*> decoded;
  const auto texture = [&](const assets::MaterialInfo& m, const assets::TextureRef& t,
                           bool srgb) -> const Texture* {
    const auto key = std::make_pair(t.path, srgb);
    if (auto it = decoded.find(key); it != decoded.end()) return it->second;
    std::string problem;
    cv::Mat image = Decode(t, mesh_file, &problem);
    if (image.empty()) {
      const std::string message = fmt::format("{}: material '{}': {} texture '{}' {}",
                                              mesh_file.string(), m.name, t.kind, t.path, problem);
      if (missing == MissingTexture::kError)
        throw Error(message +
                    " (set the object's missing_textures: warn to render its flat "
                    "colour instead)");
      log::Warn("{}; rendered with the material's flat factor", message);
      decoded.emplace(key, nullptr);
      return nullptr;
    }
    if (image.depth() != CV_8U && image.depth() != CV_16U) image.convertTo(image, CV_8U);
    look.textures.push_back(std::make_unique<Texture>(
        fmt::format("{}:{}", mesh_file.filename().string(), t.path), ToTexels(image, srgb),
        srgb ? TexelEncoding::kSrgb : TexelEncoding::kLinear));
    decoded.emplace(key, look.textures.back().get());
    return look.textures.back().get();
  };
  for (const assets::MaterialInfo& m : report.materials) {
    PartMaterial p;
    p.name = m.name;
    p.base_color = Rgb(m.base_color);
    p.opacity = static_cast<float>(m.opacity * m.base_color[3]);
    p.metallic = static_cast<float>(m.metallic.value_or(0.0));
    p.roughness = static_cast<float>(m.roughness.value_or(0.5));
    p.emissive = Eigen::Vector3d(m.emissive[0], m.emissive[1], m.emissive[2]).cast<float>();
    std::string metallic_roughness_path;
    for (const assets::TextureRef& t : m.textures)
      if (t.kind == "metallic_roughness") metallic_roughness_path = t.path;
    for (const assets::TextureRef& t : m.textures) {
      if (t.kind == "base_color") {
        if (!p.base_color_map) p.base_color_map = texture(m, t, true);
      } else if (t.kind == "normal") {
        if (!p.normal_map) p.normal_map = texture(m, t, false);
      } else if (t.kind == "metallic_roughness") {
        p.metallic_roughness_map = texture(m, t, false);
      } else if (t.kind == "metallic" || t.kind == "roughness") {
        // glTF's combined map is also listed under these roles: read it once, as glTF reads it.
        if (t.path == metallic_roughness_path) continue;
        (t.kind == "metallic" ? p.metallic_map : p.roughness_map) = texture(m, t, false);
      } else if (t.kind == "emissive") {
        p.emissive_map = texture(m, t, true);
        // An emissive texture without a factor is glTF's factor 1 (OBJ's map_Ke has none).
        if (p.emissive.isZero()) p.emissive = Eigen::Vector3f::Ones();
      } else if (t.kind == "opacity") {
        p.opacity_map = texture(m, t, false);
      } else if (t.kind == "bump") {
        log::Warn("{}: material '{}': bump map '{}' is not used (a normal map is)",
                  mesh_file.string(), m.name, t.path);
      }
    }
    // Cut-outs: glTF's MASK at its cutoff, BLEND as a mask at 0.5 (no translucency here);
    // other formats when they have an opacity map (a `d` below 1 alone stays opaque).
    if (m.alpha_mode == "MASK") {
      p.alpha_cutoff = static_cast<float>(m.alpha_cutoff);
    } else if (m.alpha_mode == "BLEND" || (m.alpha_mode.empty() && p.opacity_map)) {
      p.alpha_cutoff = 0.5f;
    }
    look.parts.push_back(std::move(p));
  }
  return look;
}

std::vector<std::unique_ptr<ObjectLook>> LoadObjectLooks(
    const std::vector<scene::LoadedObject>& objects) {
  std::vector<std::unique_ptr<ObjectLook>> looks;
  for (const scene::LoadedObject& o : objects) {
    const bool file = o.spec.appearance == scene::Appearance::kFile ||
                      (o.spec.appearance == scene::Appearance::kAuto && HasOwnMaterials(o.report));
    if (!file || o.report.materials.empty()) {
      if (o.spec.appearance == scene::Appearance::kFile)
        log::Warn("object '{}': appearance: file, but {} has no materials; drawn in its colour",
                  o.spec.name, o.spec.mesh.string());
      looks.push_back(nullptr);
      continue;
    }
    try {
      looks.push_back(std::make_unique<ObjectLook>(LoadObjectLook(
          o.report, o.spec.mesh,
          o.spec.missing_textures_warn ? MissingTexture::kWarn : MissingTexture::kError)));
    } catch (const Error& e) {
      throw Error(fmt::format("object '{}': {}", o.spec.name, e.what()));
    }
  }
  return looks;
}

std::vector<const ObjectLook*> LookPointers(const std::vector<std::unique_ptr<ObjectLook>>& looks) {
  std::vector<const ObjectLook*> out;
  for (const auto& l : looks) out.push_back(l.get());
  return out;
}

}  // namespace cad2skill::render
