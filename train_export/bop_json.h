// Reading the BOP scene files' entries (bop.h): private to train_export/ (nlohmann types), with
// every key and array size checked, so a damaged file is an Error naming it and the key.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/pose.h"

namespace cad2skill::train_export::bop {

// cam_K of one scene_camera.json entry: fx, fy, cx, cy (width and height left 0).
CameraIntrinsics ReadIntrinsics(const nlohmann::ordered_json& camera,
                                const std::filesystem::path& file);

// cam_R_m2c and cam_t_m2c (mm) of one scene_gt.json entry, in metres.
Pose ReadCameraFromObject(const nlohmann::ordered_json& gt, const std::filesystem::path& file);

}  // namespace cad2skill::train_export::bop
