// Image textures of a mesh's materials: 8-bit texels (sRGB for colour maps, linear for data)
// with their mip chain, looked up with repeat addressing and bilinear filtering on the nearest
// level. The rasterizer uploads the same bytes (SRGB8_ALPHA8 or RGBA8), so both renderers
// filter the same texels, and llvmpipe samples 8-bit textures on its fast paths.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/image.h"

namespace cad2skill::render {

// How a texture's bytes hold its values: kSrgb, the colour channels sRGB-encoded (alpha, the
// 4th channel, linear), as OpenGL's SRGB8_ALPHA8; kLinear, value = byte / 255.
enum class TexelEncoding { kSrgb, kLinear };

// How a triangle's texture coordinates run over it: the directions (object frame) of +u and +v,
// dP/du and dP/dv, and texture units per metre. `valid` is false when its UVs or its area are
// degenerate (the vectors are then zero). Both renderers' normal maps and the path tracer's
// filter footprint use it.
struct UvFrame {
  Eigen::Vector3f du = Eigen::Vector3f::Zero(), dv = Eigen::Vector3f::Zero();
  float uv_per_metre = 0;
  bool valid = false;
};
UvFrame TriangleUvFrame(const Eigen::Vector3f& p0, const Eigen::Vector3f& p1,
                        const Eigen::Vector3f& p2, const Eigen::Vector2f& t0,
                        const Eigen::Vector2f& t1, const Eigen::Vector2f& t2);

class Texture {
 public:
  // `texels`: linear values in [0, 1] (clamped), row 0 at v = 0 (the image's bottom row, as
  // OpenGL and assimp's UVs have it), 1 to 4 channels. Builds the chain down to 1 x 1, each level
  // the 2 x 2 mean of the one above in linear values (sizes halved and rounded down, as
  // OpenGL's), then stores every level as bytes. Throws Error when it is empty.
  Texture(std::string name, const Image<float>& texels,
          TexelEncoding encoding = TexelEncoding::kLinear);

  const std::string& name() const { return name_; }
  TexelEncoding encoding() const { return encoding_; }
  int width() const { return levels_.front().width(); }
  int height() const { return levels_.front().height(); }
  int channels() const { return levels_.front().channels(); }
  int levels() const { return static_cast<int>(levels_.size()); }
  const Image<std::uint8_t>& level(int i) const { return levels_.at(static_cast<std::size_t>(i)); }
  // The linear value of one stored texel.
  float Texel(int level, int x, int y, int c) const;

  // The texel values at (u, v) (repeating; a texel's centre at ((x + 0.5) / w, (y + 0.5) / h)),
  // filtered over a footprint of `footprint_uv` texture widths: bilinear on the level nearest
  // log2(footprint * max(width, height)) (OpenGL's LINEAR_MIPMAP_NEAREST: half the texel reads
  // of trilinear, which llvmpipe pays per pixel). Channels beyond channels() are 0 (alpha: 1).
  Eigen::Vector4f Sample(const Eigen::Vector2f& uv, float footprint_uv) const;
  // Bilinear on one level.
  Eigen::Vector4f SampleLevel(const Eigen::Vector2f& uv, int level) const;

 private:
  std::string name_;
  TexelEncoding encoding_;
  std::vector<Image<std::uint8_t>> levels_;
  const float* decode_[4];  // per channel: byte -> linear value
};

}  // namespace cad2skill::render
