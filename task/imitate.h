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
#include "trajectory/foreground.h"
#include "trajectory/gating.h"
#include "trajectory/mono_depth.h"
#include "trajectory/table_plane.h"
#include "trajectory/tracks.h"

namespace cad2skill::task {

struct ImitateConfig {
  Pose robot_from_camera = Pose::Identity();
  Eigen::Vector3d approach_axis{0, 0, 1};  // robot frame
  double approach_offset_m = 0.05;
  // Which of the two the config gave. The approach direction: approach_axis when given; else the
  // robot's z when robot_from_camera is given; else the table's normal from the recording's
  // depth (toward the camera). An axis that points into the table is refused (table_check).
  bool robot_from_camera_given = false, approach_axis_given = false;
  trajectory::PlaneFitOptions table;
  bool table_check = true;
  trajectory::TrackOptions tracks;
  segmentation::SegmentOptions segment;
  dmp::DmpParams dmp;
  double min_travel_m = 0.05;  // objects that move less are static (boxes), not task objects
  float confidence = 0.25f;    // detector threshold
  // Optional monocular depth model for detections without valid depth (model empty: off; then
  // depth is interpolated from neighbouring frames).
  trajectory::MonoDepthOptions depth_model;
  trajectory::ForegroundOptions foreground;  // the hand with no model (hand: auto)
  trajectory::GateOptions gate;              // tracks through weak and missed detections
  // Detect on overlapping tiles of the frame when the letterboxed frame would shrink the pieces:
  // tiles of the model's input / tile_scale pixels (so the frame is seen at that scale); "auto"
  // tiles when the whole frame would be seen at under 0.8 x tile_scale, "on" always, "off" never.
  std::string tiles = "auto";
  double tile_scale = 0.65;
  // Boxes of different object classes overlapping by this probiou are one object: the most
  // confident stays (1, the default: off; measured in docs/imitation.md).
  double cross_class_iou = 1;
};

// Reads `imitate:` keys (robot_from_camera as 16 numbers row-major, approach_axis,
// approach_offset_m, table {inlier_m, min_inlier_fraction, check}, kalman, gmm, release, dmp,
// depth_model, foreground, gate, tiles, min_travel_m, confidence). Violations are recorded.
ImitateConfig ReadImitateConfig(ConfigNode& root);
// An empty `file`: the defaults with the overrides applied (`--set` without `--config`).
ImitateConfig LoadImitateConfig(const std::filesystem::path& file,
                                const std::vector<std::string>& overrides = {});

struct ImitateOptions {
  std::filesystem::path recording, out;
  std::filesystem::path objects_model;  // ONNX
  std::filesystem::path detections;     // or a folder of NNNNNN.txt
  std::vector<std::string> names;       // class names of the label files
  // Where the hand comes from: "auto" (the RGB-D foreground tracker, no model), "none" (the
  // objects' own hand class: the objects model's or the label files'), or a YOLO ONNX model with
  // a hand class. Empty: "none" when the objects have a hand class, else "auto". With a model,
  // the foreground tracker runs too and their disagreement is reported per frame.
  std::string hand;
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
  std::vector<int> frame_indices;                 // the recording's frame numbers
  std::vector<std::string> names;                 // every class, hand first
  std::vector<int> detections_per_class;          // frames with a detection, hand first
  std::string hand_source;                        // "foreground", "model" or "detections"
  trajectory::GateStats gate;                     // per class of `names`
  int hand_compared = 0, hand_disagreements = 0;  // model vs foreground, frames
  std::vector<double> hand_depth_m;  // the foreground hand's own depth per frame (NaN: none)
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
    // Frames where the truth shows at least half of the piece (truth/visibility), and those of
    // them with a track; -1 where the recording has no visibility truth.
    int visible_frames = -1, tracked_visible_frames = 0;
    int tracked_frames = 0, detected_frames = 0;
  };
  std::vector<Piece> pieces;
  int max_grasp_error = 0, max_release_error = 0;  // absolute, over the pieces found
  double min_coverage = -1;  // the least of tracked_visible / visible over the pieces
  // The hand track against truth/hand.csv (the palm centre) where the hand is in view.
  double hand_median_error_m = -1;
  int hand_frames_compared = 0;
};
TruthComparison CompareWithTruth(const ImitateResult& result,
                                 const std::filesystem::path& events_json);
// `evaluation.json` contents.
std::string TruthComparisonJson(const TruthComparison& c);
// CompareWithTruth, written to `dir`/evaluation.json (temporary name, renamed); `imitate
// --truth` and the pipeline's imitate stage both evaluate through it.
TruthComparison WriteTruthEvaluation(const ImitateResult& result,
                                     const std::filesystem::path& events_json,
                                     const std::filesystem::path& dir);

}  // namespace cad2skill::task
