// `cad2skill imitate`: one RGB-D recording to a task model (docs/imitation.md). Detections come
// from ONNX models run on every frame (objects: an OBB model; hand: any YOLO model, its class
// chosen by name) or from a folder of YOLO-OBB label files, one per frame (`detect --out`'s txt
// or a simulated recording's truth/labels). Then trajectories, segmentation, DMPs, the task.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/pose.h"
#include "dmp/dmp.h"
#include "segmentation/segment.h"
#include "task/task_model.h"
#include "trajectory/mono_depth.h"
#include "trajectory/tracks.h"

namespace cad2skill::task {

struct ImitateConfig {
  Pose robot_from_camera = Pose::Identity();
  Eigen::Vector3d approach_axis{0, 0, 1};  // robot frame
  double approach_offset_m = 0.05;
  trajectory::TrackOptions tracks;
  segmentation::SegmentOptions segment;
  dmp::DmpParams dmp;
  double min_travel_m = 0.05;  // objects that move less are static (boxes), not task objects
  float confidence = 0.25f;    // detector threshold
  // Optional monocular depth model for detections without valid depth (model empty: off; then
  // depth is interpolated from neighbouring frames).
  trajectory::MonoDepthOptions depth_model;
};

// Reads `imitate:` keys (robot_from_camera as 16 numbers row-major, approach_axis,
// approach_offset_m, kalman, gmm, release, dmp, depth_model, min_travel_m, confidence). Violations
// are recorded.
ImitateConfig ReadImitateConfig(ConfigNode& root);
ImitateConfig LoadImitateConfig(const std::filesystem::path& file,
                                const std::vector<std::string>& overrides = {});

struct ImitateOptions {
  std::filesystem::path recording, out;
  std::filesystem::path objects_model, hand_model;  // ONNX
  std::filesystem::path detections;                 // or a folder of NNNNNN.txt
  std::vector<std::string> names;                   // class names of the label files
  std::string hand_class = "hand";
  std::vector<std::string> pieces;  // the task's objects; empty: every object that moves
  // Objects known not to move (the boxes, fixtures): never task objects, whatever their
  // detections do (a box whose detection jumps to a piece placed in it seems to travel).
  std::vector<std::string> fixtures;
  double drop_detections = 0;  // robustness studies: drop this fraction at random
  std::uint64_t seed = 0;
  ImitateConfig config;
};

struct ImitateResult {
  TaskModel task;
  segmentation::Segmentation segmentation;
  std::vector<trajectory::Track> tracks;  // hand first
  std::vector<std::string> static_objects;
  std::vector<double> times;
  std::vector<int> detections_per_class;  // frames with a detection, hand first
};

// Writes into options.out: trajectories/*.csv, segmentation.json, task.json, summary.md.
ImitateResult RunImitation(const ImitateOptions& options);

// Against a simulated recording's truth/events.json: the order, and per piece the grasp and
// release frame errors (estimated - true).
struct TruthComparison {
  bool order_correct = false;
  std::vector<std::string> true_order, found_order;
  struct Piece {
    std::string name;
    bool found = false;
    int grasp_error = 0, release_error = 0;
  };
  std::vector<Piece> pieces;
  int max_grasp_error = 0, max_release_error = 0;  // absolute, over the pieces found
};
TruthComparison CompareWithTruth(const ImitateResult& result,
                                 const std::filesystem::path& events_json);
// `evaluation.json` contents.
std::string TruthComparisonJson(const TruthComparison& c);

}  // namespace cad2skill::task
