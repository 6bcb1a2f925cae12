// Image textures of a mesh's materials: linear float texels with their mip chain, looked up
// with repeat addressing and trilinear filtering. The rasterizer uploads the same levels, so
// both renderers filter the same texels.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/image.h"

namespace cad2skill::render {

class Texture {
 public:
  // `texels`: row 0 at v = 0 (the image's bottom row, as OpenGL and assimp's UVs have it), 1 to 4
  // channels. Builds the chain down to 1 x 1, each level the 2 x 2 mean of the one above
  // (sizes halved and rounded down, as OpenGL's). Throws Error when it is empty.
  Texture(std::string name, Image<float> texels);

  const std::string& name() const { return name_; }
  int width() const { return levels_.front().width(); }
  int height() const { return levels_.front().height(); }
  int channels() const { return levels_.front().channels(); }
  int levels() const { return static_cast<int>(levels_.size()); }
  const Image<float>& level(int i) const { return levels_.at(static_cast<std::size_t>(i)); }

  // The texel values at (u, v) (repeating; a texel's centre at ((x + 0.5) / w, (y + 0.5) / h)),
  // filtered over a footprint of `footprint_uv` texture widths: bilinear on the level nearest
  // log2(footprint * max(width, height)) (OpenGL's LINEAR_MIPMAP_NEAREST: half the texel reads
  // of trilinear, which llvmpipe pays per pixel). Channels beyond channels() are 0 (alpha: 1).
  Eigen::Vector4f Sample(const Eigen::Vector2f& uv, float footprint_uv) const;
  // Bilinear on one level.
  Eigen::Vector4f SampleLevel(const Eigen::Vector2f& uv, int level) const;

 private:
  std::string name_;
  std::vector<Image<float>> levels_;
};

}  // namespace cad2skill::render
