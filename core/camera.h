// Pinhole camera intrinsics in OpenCV's convention: x right, y down, z forward; pixel (0, 0)
// is the centre of the top-left pixel, so the image spans [-0.5, width - 0.5].
#pragma once

#include <filesystem>
#include <optional>

#include <Eigen/Core>

namespace cad2skill {

struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 572.4114;  // defaults: the LineMOD / BOP Primesense camera
  double fy = 573.5704;
  double cx = 325.2611;
  double cy = 242.0490;

  // Pixel of a point in the camera frame; nullopt when it is not in front (z <= 0).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_camera) const {
    if (!(point_in_camera.z() > 0)) return std::nullopt;
    return Eigen::Vector2d(fx * point_in_camera.x() / point_in_camera.z() + cx,
                           fy * point_in_camera.y() / point_in_camera.z() + cy);
  }
  // Back-projection of pixel (u, v) at depth z: X = (u - cx) z / fx, Y = (v - cy) z / fy.
  Eigen::Vector3d Unproject(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
  // The same camera at another resolution (focal lengths and centre scaled).
  CameraIntrinsics Resized(int new_width, int new_height) const;
};

// Reads a RealSense-style intrinsics JSON: {"width", "height", "fx", "fy", "ppx", "ppy", ...}
// (also accepted: "cx"/"cy"). Throws Error naming the file and key.
CameraIntrinsics ReadIntrinsicsJson(const std::filesystem::path& file);

}  // namespace cad2skill
