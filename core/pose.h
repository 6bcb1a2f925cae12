// Rigid transforms. Frames are named in variables as `a_from_b`: a point in frame b maps to
// frame a by `point_in_a = a_from_b * point_in_b`, and `a_from_b * b_from_c` is `a_from_c`.
// Metres, right-handed; the camera frame is OpenCV's (x right, y down, z forward).
#pragma once

#include <array>

#include <Eigen/Geometry>

namespace cad2skill {

using Pose = Eigen::Isometry3d;

// Row-major 4x4, the layout of poses in JSON outputs.
inline std::array<double, 16> ToRowMajor(const Pose& pose) {
  std::array<double, 16> out{};
  const Eigen::Matrix4d m = pose.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[4 * r + c] = m(r, c);
  return out;
}

inline Pose FromRowMajor(const std::array<double, 16>& values) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = values[4 * r + c];
  Pose pose;
  pose.matrix() = m;
  return pose;
}

}  // namespace cad2skill
