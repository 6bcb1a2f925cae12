// The BOP scene format (the BOP challenge's layout, bop.felk.cvut.cz): one place for its file
// names, keys and units. dataset/'s scene renderer writes it through this header and the YOLO
// conversion (yolo_dataset.h) reads it through bop_json.h, so writer and reader cannot drift.
// Per scene folder: rgb/VVVVVV.jpg|png, depth/VVVVVV.png, mask/ and mask_visib/VVVVVV_KKKKKK.png,
// scene_camera.json, scene_gt.json and scene_gt_info.json (keys: view ids "0", "1", ...).
// Translations are in millimetres, rotations row-major.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/pose.h"

namespace cad2skill::train_export::bop {

inline constexpr const char* kCameraFile = "scene_camera.json";
inline constexpr const char* kGtFile = "scene_gt.json";
// Written last by the renderer: its presence marks a scene folder as complete.
inline constexpr const char* kGtInfoFile = "scene_gt_info.json";

// A view's or a scene's number as BOP writes it: 000042.
std::string Id(int index);
// The mask file of instance `instance` in view `view`: VVVVVV_KKKKKK.png.
std::string MaskName(int view, int instance);

// [x, y, w, h] of a mask's set pixels, [-1, -1, -1, -1] (BOP's value) when none is set.
std::array<int, 4> MaskBox(const Image<std::uint8_t>& mask);

// One instance of one view: its pose (scene_gt.json) and its visibility (scene_gt_info.json).
struct Instance {
  Pose camera_from_object = Pose::Identity();
  int obj_id = 1;       // the object's number, from 1
  int instance_id = 0;  // its index in the scene record
  std::array<int, 4> bbox_visib{-1, -1, -1, -1};
  int px_count_visib = 0;
  // From the amodal mask, when there is one: bbox_obj, px_count_all (= px_count_valid) and
  // visib_fract = px_count_visib / px_count_all.
  bool amodal = false;
  std::array<int, 4> bbox_obj{-1, -1, -1, -1};
  int px_count_all = 0;
};

struct View {
  CameraIntrinsics intrinsics;
  Pose camera_from_world = Pose::Identity();
  double depth_scale_mm = 0.1;  // millimetres per depth PNG unit
  std::vector<Instance> instances;
};

// The texts of a scene's scene_camera.json, scene_gt.json and scene_gt_info.json for `views`
// (view ids 0, 1, ... in order).
struct SceneFiles {
  std::string camera, gt, gt_info;
};
SceneFiles SceneJson(const std::vector<View>& views);

}  // namespace cad2skill::train_export::bop
