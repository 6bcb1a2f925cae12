#include "render/texture.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "core/error.h"

namespace cad2skill::render {
namespace {

// The 2 x 2 mean of `above` at half its size (rounded down, at least 1); an odd last row or
// column is folded into the texel before it.
Image<float> Halve(const Image<float>& above) {
  const int w = std::max(1, above.width() / 2), h = std::max(1, above.height() / 2);
  const int c = above.channels();
  Image<float> out(w, h, c, 0.f);
  for (int y = 0; y < h; ++y) {
    const int y0 = std::min(2 * y, above.height() - 1),
              y1 = std::min(2 * y + 1, above.height() - 1);
    for (int x = 0; x < w; ++x) {
      const int x0 = std::min(2 * x, above.width() - 1),
                x1 = std::min(2 * x + 1, above.width() - 1);
      for (int k = 0; k < c; ++k) {
        out.at(x, y, k) = 0.25f * (above.at(x0, y0, k) + above.at(x1, y0, k) + above.at(x0, y1, k) +
                                   above.at(x1, y1, k));
      }
    }
  }
  return out;
}

int Wrap(int i, int n) { return ((i % n) + n) % n; }

// byte -> linear value tables: sRGB (OpenGL's decode) and byte / 255.
struct Tables {
  float srgb[256], linear[256];
  Tables() {
    for (int i = 0; i < 256; ++i) {
      const double v = i / 255.0;
      linear[i] = static_cast<float>(v);
      srgb[i] = static_cast<float>(v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4));
    }
  }
};
const Tables& DecodeTables() {
  static const Tables t;
  return t;
}

std::uint8_t Encode(float v, bool srgb) {
  double x = std::clamp(static_cast<double>(v), 0.0, 1.0);  // NaN -> 0
  if (!(x >= 0)) x = 0;
  if (srgb) x = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055;
  return static_cast<std::uint8_t>(std::lround(255.0 * x));
}

Image<std::uint8_t> Quantize(const Image<float>& img, bool srgb) {
  Image<std::uint8_t> out(img.width(), img.height(), img.channels());
  const int c = img.channels();
  for (std::size_t i = 0; i < img.size(); ++i)
    out.data()[i] = Encode(img.data()[i], srgb && static_cast<int>(i % c) < 3);
  return out;
}

}  // namespace

UvFrame TriangleUvFrame(const Eigen::Vector3f& p0, const Eigen::Vector3f& p1,
                        const Eigen::Vector3f& p2, const Eigen::Vector2f& t0,
                        const Eigen::Vector2f& t1, const Eigen::Vector2f& t2) {
  UvFrame f;
  // dP/du and dP/dv from the triangle's edges in position and in UV.
  const Eigen::Vector3f e1 = p1 - p0, e2 = p2 - p0;
  const Eigen::Vector2f d1 = t1 - t0, d2 = t2 - t0;
  const float det = d1.x() * d2.y() - d2.x() * d1.y();
  const float area2 = e1.cross(e2).norm();
  if (!(std::abs(det) > 1e-12f) || !(area2 > 0)) return f;
  f.du = (e1 * d2.y() - e2 * d1.y()) / det;
  f.dv = (e2 * d1.x() - e1 * d2.x()) / det;
  f.uv_per_metre = std::sqrt(std::abs(det) / area2);
  f.valid = true;
  return f;
}

Texture::Texture(std::string name, const Image<float>& texels, TexelEncoding encoding)
    : name_(std::move(name)), encoding_(encoding) {
  if (texels.empty() || texels.channels() < 1 || texels.channels() > 4)
    throw Error(fmt::format("texture '{}': {}x{} with {} channel(s) is not an image", name_,
                            texels.width(), texels.height(), texels.channels()));
  const bool srgb = encoding == TexelEncoding::kSrgb;
  const Tables& t = DecodeTables();
  for (int c = 0; c < 4; ++c) decode_[c] = srgb && c < 3 ? t.srgb : t.linear;
  Image<float> linear = texels;
  levels_.push_back(Quantize(linear, srgb));
  while (linear.width() > 1 || linear.height() > 1) {
    linear = Halve(linear);
    levels_.push_back(Quantize(linear, srgb));
  }
}

float Texture::Texel(int level, int x, int y, int c) const {
  return decode_[c][levels_.at(static_cast<std::size_t>(level)).at(x, y, c)];
}

Eigen::Vector4f Texture::SampleLevel(const Eigen::Vector2f& uv, int level) const {
  const Image<std::uint8_t>& img =
      levels_[static_cast<std::size_t>(std::clamp(level, 0, levels() - 1))];
  const float u = uv.x() - std::floor(uv.x()), v = uv.y() - std::floor(uv.y());
  const float x = u * static_cast<float>(img.width()) - 0.5f;
  const float y = v * static_cast<float>(img.height()) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const float tx = x - fx, ty = y - fy;
  Eigen::Vector4f out(0, 0, 0, 0);
  const int c = img.channels();
  for (int dy = 0; dy < 2; ++dy) {
    const int py = Wrap(y0 + dy, img.height());
    for (int dx = 0; dx < 2; ++dx) {
      const int px = Wrap(x0 + dx, img.width());
      const float w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty);
      const std::uint8_t* t = &img.at(px, py, 0);
      for (int k = 0; k < c; ++k) out[k] += w * decode_[k][t[k]];
    }
  }
  if (c < 4) out[3] = 1.f;
  return out;
}

Eigen::Vector4f Texture::Sample(const Eigen::Vector2f& uv, float footprint_uv) const {
  const float texels = footprint_uv * static_cast<float>(std::max(width(), height()));
  const float lod = texels > 1.f ? std::log2(texels) : 0.f;
  // OpenGL's nearest level: 0 up to lod 0.5, else ceil(lod + 0.5) - 1.
  if (!(lod > 0.5f)) return SampleLevel(uv, 0);  // also NaN
  const int level = static_cast<int>(std::ceil(lod + 0.5f)) - 1;
  return SampleLevel(uv, std::min(level, levels() - 1));
}

}  // namespace cad2skill::render
