// Per-frame detections of a recording to 3D trajectories: each class's best detection per frame,
// its centre's depth (median of the valid depths in a small window inside the box, not one
// pixel), back-projected with the intrinsics (X = (u - ppx) Z / fx, Y = (v - ppy) Z / fy);
// detections without valid depth get Z interpolated in time from neighbouring frames; frames
// without a detection carry the last value forward (the paper); then a constant-velocity
// Kalman filter with an RTS smoother. Every filled value is flagged.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/image.h"
#include "detect/obb_postprocess.h"
#include "trajectory/kalman.h"

namespace cad2skill::trajectory {

using FrameDetections = std::vector<detect::Detection>;  // class ids index the track names

enum class Fill : std::uint8_t {
  kMeasured = 0,           // detection with valid depth
  kDepthInterpolated = 1,  // detection, depth interpolated from neighbouring frames
  kCarriedForward = 2,     // no detection: the last value carried forward
  kBackfilled = 3,         // before the first detection: the first value
  kDepthModel = 4,         // detection, depth from the monocular depth model (scaled to metric)
  kOutlier = 5,            // detection refused as a one-off jump: the last value carried forward
};
const char* FillName(Fill f);

struct TrackOptions {
  double window_fraction = 0.25;  // depth window: this fraction of the box's smaller side
  int min_window_px = 2, max_window_px = 12;  // half sizes
  double min_confidence = 0.0;
  KalmanParams kalman;
  // A moving piece is in front of the static scene: with the hand-free frames' depth given, a
  // window depth that is not nearer than the static scene's there by `background_margin_m`,
  // while the box moves more than max(background_min_speed_px, background_speed_fraction x its
  // larger side) per frame, is the table seen through the piece's lost readings (fast motion
  // drops them), not the piece: it is taken as no depth (interpolated in time). So is the
  // depth of a moving box whose window has valid depth on fewer than `moving_min_valid_fraction`
  // of its pixels: what fast motion leaves is the edges' mixed readings (flying pixels between
  // the piece and what is behind it). A piece at rest keeps its depth, the static scene's or not.
  double background_margin_m = 0.012;
  double background_min_speed_px = 2.0;
  double background_speed_fraction = 0.1;
  double moving_min_valid_fraction = 0;  // off: 0.5 measured worse (docs/imitation.md)
  // One-off jumps: a detected frame whose position (after the depth above) lies farther than
  // `outlier_radius_m` from the per-axis median of the detected positions within
  // `outlier_half_window_frames` frames of it (itself included; at least three of them) is
  // refused (Fill::kOutlier) and filled like a frame without a detection: a foreground centroid
  // or a depth sample that jumps for a frame or two. The median of a window of a motion that is
  // monotone along each axis is its centre sample, so steady motion keeps every sample (a
  // turnaround moves the median by what the track travels in a frame or two). 0: off.
  // A sample beside a gap (fewer than three in its window) is judged against the nearest
  // `outlier_half_window_frames` samples on each side within `outlier_reach_frames` frames: a box
  // of another thing taken for a frame as the piece disappears under the hand would otherwise be
  // carried forward through the whole gap. At most `outlier_half_window_frames`: not judged.
  double outlier_radius_m = 0.05;
  int outlier_half_window_frames = 2;
  int outlier_reach_frames = 30;
};

struct Track {
  std::string name;
  int class_id = 0;
  Eigen::MatrixXd pixel;        // frames x 2: the detection's centre (NaN: none)
  Eigen::VectorXd depth;        // frames: the window median (NaN: none or no valid depth)
  Eigen::VectorXd model_depth;  // frames: the depth model's window median where `depth` is NaN
  Eigen::MatrixXd filled;       // frames x 3, camera frame, after interpolation and carry-forward
  Eigen::MatrixXd smoothed;     // frames x 3 after the Kalman/RTS smoother
  std::vector<Fill> fill;
  int detected_frames = 0, depth_frames = 0, model_depth_frames = 0;
  int background_frames = 0;  // window depths refused as the static scene behind a moving box
  int outlier_frames = 0;  // detections refused as one-off jumps (TrackOptions::outlier_radius_m)
};

// Median of the valid (> 0, finite) depths within `half` pixels of (u, v); NaN when none.
// `valid_fraction`, when given, receives the share of the window's pixels with a valid depth.
double WindowMedianDepth(const Image<float>& depth_m, double u, double v, int half,
                         double* valid_fraction = nullptr);

// Builds one track per entry of `names` (class id = index) from the detections of every frame.
// `depth_of_frame(f)` returns frame f's depth in metres. `model_depth_of_frame(f, depth)`, when
// given, returns a dense metric depth estimate from frame f and its sensor depth (a monocular
// model scaled to the frame's valid depths, trajectory/mono_depth.h); it is asked only for frames
// where a detection has no valid depth, and those get Fill::kDepthModel instead of
// interpolation. Throws Error when a class is never detected, or detected but never with valid
// depth, naming the class.
// `measured_depth[c][f]`, when given and finite, is class c's depth in frame f measured by its
// source (the foreground hand's median over its own pixels), used instead of the window median;
// 0 or less: the source saw no depth there (interpolated like a detection without depth).
// `static_depth_m`, when given (the hand-free frames' median depth, frame-sized), refuses the
// static scene's depth behind a moving box (TrackOptions::background_margin_m).
using DepthOfFrame = std::function<Image<float>(int)>;
using ModelDepthOfFrame = std::function<Image<float>(int, const Image<float>& sensor_depth_m)>;
std::vector<Track> BuildTracks(const std::vector<std::string>& names,
                               const std::vector<FrameDetections>& detections,
                               const DepthOfFrame& depth_of_frame, const CameraIntrinsics& camera,
                               const std::vector<double>& times, const TrackOptions& options,
                               const ModelDepthOfFrame& model_depth_of_frame = {},
                               const std::vector<std::vector<double>>& measured_depth = {},
                               const Image<float>& static_depth_m = {});

// The frames of `positions` (frames x 3; rows with NaN: no sample) that are one-off jumps: farther
// than `radius_m` from the per-axis median of the samples within `half_window` frames (itself
// included, at least three samples; where there are fewer, itself and the nearest `half_window`
// samples on each side within `reach` frames); none for `radius_m` 0 or less. What BuildTracks
// refuses (TrackOptions::outlier_radius_m, outlier_reach_frames).
std::vector<int> OneOffJumps(const Eigen::MatrixXd& positions, double radius_m, int half_window,
                             int reach = 0);

// Fills the rows of `positions` that hold NaN (frames x 3, a row missing when any of its values
// is): rows before the first complete one take its value (Fill::kBackfilled), later ones the last
// complete row's (Fill::kCarriedForward, the paper's rule); `fill` (one per row, resized when its
// size differs) keeps its value on complete rows. What BuildTracks does before smoothing, and
// `segment` on raw CSVs. Throws Error when no row is complete.
void FillGaps(Eigen::MatrixXd& positions, std::vector<Fill>& fill);

// Drops each detection with probability `fraction` (seeded): robustness studies.
std::vector<FrameDetections> DropDetections(const std::vector<FrameDetections>& detections,
                                            double fraction, std::uint64_t seed);

// Writes frame,time_s,x,y,z,raw_x,raw_y,raw_z,u,v,depth,fill (camera frame, metres).
std::string TrackCsv(const Track& track, const std::vector<double>& times);

// Reads a trajectory CSV with a header naming at least time_s, x, y, z (other columns are
// ignored; TrackCsv's output qualifies). Throws Error naming the file, line and column.
// With `missing` allowed, a row whose x, y and z are all empty or "nan" is a frame without a
// measurement (NaN in `position`); a row with some of them missing is still an error. With
// `prefer_raw`, the columns raw_x, raw_y, raw_z are read instead when the header has them
// (TrackCsv's positions before smoothing), and its `fill` column when present.
struct CsvReadOptions {
  bool allow_missing = false;
  bool prefer_raw = false;
};
struct CsvTrajectory {
  std::vector<double> times;
  Eigen::MatrixXd position;  // rows x 3
  bool raw = false;          // read from raw_x, raw_y, raw_z
  std::vector<Fill> fill;    // from a `fill` column (prefer_raw only); empty: none
  int missing_rows = 0;
  int first_missing_line = 0;  // 0: none
};
CsvTrajectory ReadTrajectoryCsv(const std::filesystem::path& file,
                                const CsvReadOptions& options = {});
std::string TrajectoryCsv(const std::vector<double>& times, const Eigen::MatrixXd& position);

}  // namespace cad2skill::trajectory
