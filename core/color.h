// Colour conversions between linear RGB and HSV (hue in [0, 6), one unit per sector).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace cad2skill {

// HSV with hue in [0, 6) (sectors red, yellow, green, cyan, blue, magenta), saturation and value
// in [0, 1], to RGB. Hues outside [0, 6) wrap.
inline Eigen::Vector3d HsvToRgb(double hue, double saturation, double value) {
  hue = std::fmod(hue, 6.0);
  if (hue < 0) hue += 6.0;
  const int sector = std::min(static_cast<int>(hue), 5);
  const double f = hue - sector, p = value * (1 - saturation), q = value * (1 - saturation * f),
               t = value * (1 - saturation * (1 - f));
  const Eigen::Vector3d rgb[6] = {{value, t, p}, {q, value, p}, {p, value, t},
                                  {p, q, value}, {t, p, value}, {value, p, q}};
  return rgb[sector];
}

// The inverse of HsvToRgb: {hue in [0, 6), saturation, value}; a grey has hue 0.
inline Eigen::Vector3d RgbToHsv(const Eigen::Vector3d& rgb) {
  const double value = rgb.maxCoeff(), low = rgb.minCoeff(), chroma = value - low;
  const double saturation = value > 0 ? chroma / value : 0.0;
  double hue = 0;
  if (chroma > 0) {
    if (value == rgb.x()) {
      hue = (rgb.y() - rgb.z()) / chroma;
    } else if (value == rgb.y()) {
      hue = 2 + (rgb.z() - rgb.x()) / chroma;
    } else {
      hue = 4 + (rgb.x() - rgb.y()) / chroma;
    }
    if (hue < 0) hue += 6;
  }
  return {hue, saturation, value};
}

}  // namespace cad2skill
