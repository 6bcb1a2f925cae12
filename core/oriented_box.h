// An oriented rectangle in image coordinates (pixels, x right, y down). Pixel-corner convention:
// pixel (i, j) covers [i, i + 1] x [j, j + 1], so a mask's boxes enclose whole pixels and a box
// over the full image is [0, width] x [0, height].
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>

namespace cad2skill {

struct OrientedBox {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double width = 0;      // along the direction at angle_rad
  double height = 0;     // perpendicular to it
  double angle_rad = 0;  // rotation of the width axis from +x, towards +y

  // Corners in order around the box: c + (-w/2, -h/2), (+w/2, -h/2), (+w/2, +h/2), (-w/2, +h/2)
  // in the box's axes.
  std::array<Eigen::Vector2d, 4> Corners() const {
    const Eigen::Vector2d u(std::cos(angle_rad), std::sin(angle_rad));
    const Eigen::Vector2d v(-u.y(), u.x());
    const Eigen::Vector2d a = 0.5 * width * u, b = 0.5 * height * v;
    return {center - a - b, center + a - b, center + a + b, center - a + b};
  }
  double Area() const { return width * height; }
};

}  // namespace cad2skill
