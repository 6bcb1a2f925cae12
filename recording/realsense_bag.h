// RealSense `.bag` recordings (RealSense Viewer, rs-record, librealsense's recorder): the
// librealsense topic layout over ROS1 bags, e.g.
//   /device_0/sensor_0/Depth_0/image/data        sensor_msgs/Image (16UC1 / mono16)
//   /device_0/sensor_0/Depth_0/info/camera_info  sensor_msgs/CameraInfo
//   /device_0/sensor_1/Color_0/image/data        sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8)
//   /device_0/sensor_1/Color_0/tf/0              geometry_msgs/Transform (reference_from_color)
//   /device_0/sensor_0/option/Depth Units/value  std_msgs/Float32 (metres per unit)
// Depth is registered to the colour camera when read (each depth pixel's footprint re-projected
// with both intrinsics and the colour-to-depth extrinsics, nearest surface kept), so the rest of
// cad2skill sees the same aligned streams as in the folder format.
#pragma once

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "core/camera.h"
#include "core/image.h"
#include "recording/bag.h"
#include "recording/recording.h"

namespace cad2skill::recording {

struct BagSource {
  explicit BagSource(const std::filesystem::path& file) : reader(file) {}
  BagReader reader;
  std::mutex mutex;                         // the reader's chunk cache
  std::vector<BagMessageRef> color, depth;  // per frame of the Recording
  CameraIntrinsics depth_camera;
  // Depth camera to colour camera; nullopt when depth already is the colour camera's (aligned
  // recordings, or streams of the same intrinsics without extrinsics).
  std::optional<Eigen::Isometry3d> color_from_depth;
};

// Opens a RealSense bag as a Recording: frames are colour frames paired with the depth frame
// nearest in time (within half a colour frame period); the error lists the frames of either
// stream without a partner, and names the topics present when there is no colour or depth
// stream.
Recording OpenBagRecording(const std::filesystem::path& file);

Image<std::uint8_t> ReadBagColor(BagSource& bag, const BagMessageRef& message,
                                 const CameraIntrinsics& expected);
// Raw depth units, registered to the colour camera.
Image<std::uint16_t> ReadBagDepth(BagSource& bag, const BagMessageRef& message,
                                  const StreamIntrinsics& color);

// Depth (raw units) of `depth_camera` re-projected into `color_camera`: each depth pixel's square
// is projected by its corners and fills the colour pixels it covers; where several land on one
// pixel the nearest wins. Invalid (0) stays invalid.
Image<std::uint16_t> AlignDepthToColor(const Image<std::uint16_t>& depth,
                                       const CameraIntrinsics& depth_camera,
                                       const CameraIntrinsics& color_camera,
                                       const Eigen::Isometry3d& color_from_depth,
                                       double depth_scale);

// Writes a recording as a RealSense-layout bag (depth already registered: both streams carry the
// colour intrinsics), e.g. to hand a simulated demonstration to tools that read bags.
void WriteRealSenseBag(const Recording& recording, const std::filesystem::path& file,
                       BagCompression compression = BagCompression::kLz4);

// sensor_msgs/Image and CameraInfo, geometry_msgs/Transform and std_msgs/Float32, serialized as
// in a RealSense bag (for tests and tools that write one).
std::vector<std::uint8_t> ImageMessage(std::uint64_t stamp_ns, const std::string& encoding,
                                       int width, int height, int bytes_per_pixel,
                                       const void* pixels);
std::vector<std::uint8_t> CameraInfoMessage(const CameraIntrinsics& camera,
                                            const std::array<double, 5>& coeffs);
std::vector<std::uint8_t> TransformMessage(const Eigen::Isometry3d& transform);
std::vector<std::uint8_t> Float32Message(float value);

}  // namespace cad2skill::recording
