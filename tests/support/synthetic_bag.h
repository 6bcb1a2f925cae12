// Test helper: a RealSense-layout bag with known streams (recording/realsense_bag.h).
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>

#include "core/camera.h"
#include "recording/bag.h"
#include "recording/realsense_bag.h"

namespace cad2skill::testing {

// A RealSense-layout bag: depth camera (the reference) 64x48, colour camera 80x60 with its own
// intrinsics, 15 mm to the depth camera's right. Depth: a wall at 1.2 m with a square at 0.5 m.
struct SyntheticBag {
  CameraIntrinsics depth_camera, color_camera;
  Eigen::Isometry3d ref_from_color = Eigen::Isometry3d::Identity();
  int frames = 12;
  std::vector<int> drop_depth;

  SyntheticBag() {
    depth_camera.width = 64;
    depth_camera.height = 48;
    depth_camera.fx = depth_camera.fy = 50;
    depth_camera.cx = 31.5;
    depth_camera.cy = 23.5;
    color_camera.width = 80;
    color_camera.height = 60;
    color_camera.fx = 70;
    color_camera.fy = 71;
    color_camera.cx = 40.2;
    color_camera.cy = 29.7;
    ref_from_color.translation() = Eigen::Vector3d(0.015, 0, 0);
  }
  static std::uint16_t Depth(int x, int y) {
    return (x >= 24 && x < 40 && y >= 16 && y < 32) ? 500 : 1200;
  }
  void Write(const std::filesystem::path& file, recording::BagCompression compression) const {
    recording::BagWriter w(file, compression, 64 * 1024);
    const auto depth =
        w.AddConnection("/device_0/sensor_0/Depth_0/image/data", "sensor_msgs/Image");
    const auto depth_info =
        w.AddConnection("/device_0/sensor_0/Depth_0/info/camera_info", "sensor_msgs/CameraInfo");
    const auto color =
        w.AddConnection("/device_0/sensor_1/Color_0/image/data", "sensor_msgs/Image");
    const auto color_info =
        w.AddConnection("/device_0/sensor_1/Color_0/info/camera_info", "sensor_msgs/CameraInfo");
    const auto tf = w.AddConnection("/device_0/sensor_1/Color_0/tf/0", "geometry_msgs/Transform");
    const auto units =
        w.AddConnection("/device_0/sensor_0/option/Depth Units/value", "std_msgs/Float32");
    w.Write(depth_info, 0, recording::CameraInfoMessage(depth_camera, {0, 0, 0, 0, 0}));
    w.Write(color_info, 0,
            recording::CameraInfoMessage(color_camera, {0.1, -0.2, 0.001, 0.002, 0.03}));
    w.Write(tf, 0, recording::TransformMessage(ref_from_color));
    w.Write(units, 0, recording::Float32Message(0.001f));
    std::vector<std::uint16_t> d(
        static_cast<std::size_t>(depth_camera.width * depth_camera.height));
    for (int y = 0; y < depth_camera.height; ++y)
      for (int x = 0; x < depth_camera.width; ++x)
        d[static_cast<std::size_t>(y * depth_camera.width + x)] = Depth(x, y);
    for (int i = 0; i < frames; ++i) {
      const std::uint64_t t = 5000000000ull + 33333333ull * static_cast<std::uint64_t>(i);
      std::vector<std::uint8_t> rgb(
          static_cast<std::size_t>(color_camera.width * color_camera.height * 3));
      for (std::size_t k = 0; k < rgb.size(); ++k) rgb[k] = static_cast<std::uint8_t>(k * 7 + i);
      w.Write(color, t,
              recording::ImageMessage(t, "rgb8", color_camera.width, color_camera.height, 3,
                                      rgb.data()));
      if (std::find(drop_depth.begin(), drop_depth.end(), i) == drop_depth.end())
        w.Write(depth, t + 2000000,
                recording::ImageMessage(t + 2000000, "16UC1", depth_camera.width,
                                        depth_camera.height, 2, d.data()));
    }
    w.Close();
  }
};

}  // namespace cad2skill::testing
