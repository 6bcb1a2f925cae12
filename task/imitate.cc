#include "task/imitate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_names.h"
#include "core/io.h"
#include "core/log.h"
#include "core/parse.h"
#include "core/yaml_text.h"
#include "detect/dataset.h"
#include "detect/detector.h"
#include "recording/recording.h"
#include "task/plots.h"

namespace cad2skill::task {
namespace fs = std::filesystem;

namespace {

// imitate.table, imitate.depth_background, imitate.outliers and imitate.kalman.
void ReadTableAndTracks(ConfigNode& n, ImitateConfig* config) {
  ImitateConfig& c = *config;
  {
    auto t = n.Map("table");
    t.Read("inlier_m", &c.table.inlier_m, Range::Closed(1e-4, 1));
    t.Read("min_inlier_fraction", &c.table.min_inlier_fraction, Range::Closed(0.01, 1));
    t.Read("check", &c.table_check);
    t.Finish();
  }
  {
    auto b = n.Map("depth_background");
    b.Read("margin_m", &c.tracks.background_margin_m, Range::Closed(0, 1));
    b.Read("min_speed_px", &c.tracks.background_min_speed_px, Range::Closed(0, 10000));
    b.Read("speed_fraction", &c.tracks.background_speed_fraction, Range::Closed(0, 100));
    b.Read("moving_min_valid_fraction", &c.tracks.moving_min_valid_fraction, Range::Closed(0, 1));
    b.Finish();
  }
  {
    auto j = n.Map("outliers");
    j.Read("radius_m", &c.tracks.outlier_radius_m, Range::Closed(0, 100));
    j.Read("half_window_frames", &c.tracks.outlier_half_window_frames, Range::Closed(1, 1000));
    j.Read("reach_frames", &c.tracks.outlier_reach_frames, Range::Closed(0, 100000));
    j.Finish();
  }
  {
    auto k = n.Map("kalman");
    k.Read("process_accel_mps2", &c.tracks.kalman.process_accel_mps2, Range::Positive());
    k.Read("measurement_sigma_m", &c.tracks.kalman.measurement_sigma_m, Range::Positive());
    k.Finish();
  }
}

// imitate.gmm and imitate.depth_model.
void ReadGmmAndDepthModel(ConfigNode& n, ImitateConfig* config) {
  ImitateConfig& c = *config;
  {
    auto g = n.Map("gmm");
    g.Read("components", &c.segment.components, Range::Closed(2, 10));
    g.Read("covariance_floor", &c.segment.gmm.covariance_floor, Range::Positive());
    g.Read("seed", &c.segment.gmm.seed);
    g.Finish();
  }
  {
    auto d = n.Map("depth_model");
    d.ReadPath("model", &c.depth_model.model);
    d.Read("output", &c.depth_model.output, {"depth", "inverse_depth"});
    d.Read("input_width", &c.depth_model.input_width, Range::Closed(8, 8192));
    d.Read("input_height", &c.depth_model.input_height, Range::Closed(8, 8192));
    d.Finish();
  }
}

// The segmentation's event rules: imitate.release, imitate.grasp and imitate.hand_stops.
void ReadEventRules(ConfigNode& n, ImitateConfig* config) {
  ImitateConfig& c = *config;
  {
    auto r = n.Map("release");
    r.Read("hand_search_frames", &c.segment.hand_search_frames, Range::Closed(1, 100000));
    r.Read("hand_lag_frames", &c.segment.hand_lag_frames, Range::Closed(0, 100000));
    r.Read("hand_tolerance_m", &c.segment.hand_tolerance_m, Range::Positive());
    r.Read("pick_radius_m", &c.segment.pick_radius_m, Range::Positive());
    r.Read("place_from_first_rest", &c.segment.place_from_first_rest);
    r.Read("place_clear_m", &c.segment.place_clear_m, Range::NonNegative());
    r.Finish();
  }
  {
    auto g = n.Map("grasp");
    g.Read("tolerance_m", &c.segment.grasp_tolerance_m, Range::Closed(0, 1));
    g.Read("rest_radius_m", &c.segment.rest_radius_m, Range::Positive());
    g.Read("agree_frames", &c.segment.grasp_agree_frames, Range::Closed(0, 100000));
    g.Finish();
  }
  {
    auto h = n.Map("hand_stops");
    h.Read("enabled", &c.segment.hand_stops);
    h.Read("radius_m", &c.segment.stop_radius_m, Range::Positive());
    h.Read("half_window_frames", &c.segment.stop_half_window_frames, Range::Closed(1, 1000));
    h.Read("before_frames", &c.segment.stop_before_frames, Range::Closed(0, 100000));
    h.Read("after_frames", &c.segment.stop_after_frames, Range::Closed(0, 100000));
    h.Read("match_m", &c.segment.stop_match_m, Range::Positive());
    h.Read("rounds", &c.segment.release_rounds, Range::Closed(1, 100));
    h.Read("settle_tolerance_m", &c.segment.settle_tolerance_m, Range::Positive());
    h.Finish();
  }
}

// imitate.dmp and imitate.foreground.
void ReadDmpAndForeground(ConfigNode& n, ImitateConfig* config) {
  ImitateConfig& c = *config;
  {
    auto d = n.Map("dmp");
    d.Read("basis", &c.dmp.basis, Range::Closed(2, dmp::kMaxBasis));
    d.Read("ridge", &c.dmp.ridge, Range::NonNegative());
    d.Read("alpha_y", &c.dmp.alpha_y, Range::Positive());
    d.Read("beta_y", &c.dmp.beta_y, Range::Positive());
    std::string integrator = dmp::IntegratorName(c.dmp.integrator);
    d.Read("integrator", &integrator, {"movement_primitives", "rk4-textbook"});
    c.dmp.integrator = dmp::ParseIntegrator(integrator);
    d.Read("allow_final_velocity", &c.dmp.allow_final_velocity);
    d.Finish();
  }
  {
    auto f = n.Map("foreground");
    trajectory::ForegroundOptions& g = c.foreground;
    f.Read("background_s", &g.background_s, Range::Closed(0.01, 60));
    f.Read("min_background_frames", &g.min_background_frames, Range::Closed(1, 1000));
    f.Read("min_gap_m", &g.min_gap_m, Range::Closed(0, 1));
    f.Read("noise_sigmas", &g.noise_sigmas, Range::Closed(0, 100));
    f.Read("color_threshold", &g.color_threshold, Range::Closed(0, 765));
    f.Read("dropout_color_threshold", &g.dropout_color_threshold, Range::Closed(0, 765));
    f.Read("min_area_fraction", &g.min_area_fraction, Range::Closed(0, 1));
    f.Read("border_px", &g.border_px, Range::Closed(1, 1000));
    f.Read("hand_extent_m", &g.hand_extent_m, Range::Closed(0.01, 2));
    f.Read("hand_depth_offset_m", &g.hand_depth_offset_m, Range::Closed(-1, 1));
    f.Read("ignore_piece_boxes", &g.ignore_piece_boxes);
    f.Read("moved_camera_fraction", &g.moved_camera_fraction, Range::Closed(0, 1));
    f.Finish();
  }
}

// imitate.gate.
void ReadGate(ConfigNode& n, ImitateConfig* config) {
  ImitateConfig& c = *config;
  {
    auto g = n.Map("gate");
    trajectory::GateOptions& t = c.gate;
    double floor = t.floor_confidence;
    g.Read("floor_confidence", &floor, Range::Closed(0, 1));
    t.floor_confidence = static_cast<float>(floor);
    g.Read("gate_box_sizes", &t.gate_box_sizes, Range::Closed(0, 100));
    g.Read("gate_min_px_fraction", &t.gate_min_px_fraction, Range::Closed(0, 1));
    g.Read("gate_growth", &t.gate_growth, Range::Closed(0, 1));
    g.Read("max_extrapolation_frames", &t.max_extrapolation_frames, Range::Closed(0, 100000));
    g.Read("max_gap_frames", &t.max_gap_frames, Range::Closed(0, 100000));
    g.Read("gate_max_px_fraction", &t.gate_max_px_fraction, Range::Closed(0, 10));
    g.Read("static_px_per_frame", &t.static_px_per_frame, Range::Closed(0, 1000));
    g.Read("confirm_frames", &t.confirm_frames, Range::Closed(0, 1000));
    int window = static_cast<int>(t.confirm_window);
    g.Read("confirm_window", &window, Range::Closed(0, 1000));
    t.confirm_window = static_cast<std::size_t>(window);
    g.Read("velocity_smoothing", &t.velocity_smoothing, Range::Closed(0, 1));
    g.Read("hand_rule", &t.hand_rule);
    g.Read("hand_reach_fraction", &t.hand_reach_fraction, Range::Closed(0, 10));
    g.Read("hand_gap_frames", &t.hand_gap_frames, Range::Closed(1, 100000));
    g.Read("confident_overrides_weak", &t.confident_overrides_weak);
    g.Read("prefer_confident", &t.prefer_confident);
    g.Finish();
  }
}

}  // namespace

ImitateConfig ReadImitateConfig(ConfigNode& root) {
  ImitateConfig c;
  auto n = root.Map("imitate");
  std::vector<double> m(16, 0.0);
  for (int i = 0; i < 4; ++i) m[static_cast<std::size_t>(i * 5)] = 1;
  c.robot_from_camera_given = n.Has("robot_from_camera");
  c.approach_axis_given = n.Has("approach_axis");
  n.Read("robot_from_camera", &m, 16, Range::Any());
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k)
      c.robot_from_camera.matrix()(r, k) = m[static_cast<std::size_t>(r * 4 + k)];
  std::vector<double> axis = {0, 0, 1};
  n.Read("approach_axis", &axis, 3, Range::Any());
  c.approach_axis = Eigen::Vector3d(axis[0], axis[1], axis[2]);
  if (c.approach_axis.norm() < 1e-9) n.Fail("approach_axis", "must not be zero");
  n.Read("approach_offset_m", &c.approach_offset_m, Range::NonNegative());
  ReadTableAndTracks(n, &c);
  ReadGmmAndDepthModel(n, &c);
  ReadEventRules(n, &c);
  ReadDmpAndForeground(n, &c);
  ReadGate(n, &c);
  n.Read("tiles", &c.tiles, {"auto", "on", "off"});
  n.Read("tile_scale", &c.tile_scale, Range::Closed(0.05, 4));
  n.Read("cross_class_iou", &c.cross_class_iou, Range::Closed(0, 1));
  n.Read("min_travel_m", &c.min_travel_m, Range::NonNegative());
  double conf = c.confidence;
  n.Read("confidence", &conf, Range::Closed(0, 1));
  c.confidence = static_cast<float>(conf);
  n.Finish();
  return c;
}

ImitateConfig LoadImitateConfig(const fs::path& file, const std::vector<std::string>& overrides) {
  // No file: the defaults, with the overrides applied to them.
  ConfigDocument doc = file.empty()
                           ? ConfigDocument::LoadString("imitate: {}\n", "--set", overrides)
                           : ConfigDocument::LoadFile(file, overrides);
  ConfigNode root = doc.Root();
  ImitateConfig c = ReadImitateConfig(root);
  root.Finish();
  doc.ThrowIfErrors();
  return c;
}

namespace {

cv::Mat ToBgr(const Image<std::uint8_t>& rgb) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(rgb.height(), rgb.width(), CV_8UC3, const_cast<std::uint8_t*>(rgb.data())),
               bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

Eigen::Vector3d Robot(const Pose& robot_from_camera, const Eigen::MatrixXd& m, int row) {
  return robot_from_camera * Eigen::Vector3d(m.row(row).transpose());
}

// The hand's source, resolved: the foreground tracker, a separate model, or the objects' class.
enum class HandSource { kForeground, kModel, kObjects };

// The models' detections per frame, before any tracking: OUT/detections/NNNNNN.txt (YOLO-OBB
// corners normalised, then the confidence) and its data.yaml, so that the chain can run again
// from them (`--detections OUT/detections --data OUT/detections/data.yaml`) without the models.
void WriteDetections(const fs::path& dir, const recording::Recording& rec,
                     const std::vector<std::string>& names,
                     const std::vector<trajectory::FrameDetections>& dets,
                     const CameraIntrinsics& cam) {
  fs::create_directories(dir);
  for (std::size_t f = 0; f < dets.size(); ++f) {
    std::string text;
    for (const auto& d : dets[f]) {
      text += std::to_string(d.class_id);
      for (const auto& c : d.box.Corners())
        text += fmt::format(" {:.6f} {:.6f}", c.x() / cam.width, c.y() / cam.height);
      text += fmt::format(" {:.5f}\n", d.confidence);
    }
    WriteFileAtomic(dir / (recording::FrameName(rec.frames[f].index) + ".txt"), text);
  }
  WriteFileAtomic(dir / "data.yaml",
                  "# Classes of the detections beside this file (YOLO-OBB with a confidence)\n" +
                      YamlNamesMap(names));
}

// One frame's BGR image.
cv::Mat FrameBgr(const recording::Recording& rec, int f) {
  return ToBgr(recording::ReadColor(rec, rec.frames[static_cast<std::size_t>(f)]));
}

// Detections on the whole frame and on overlapping tiles of tw x th pixels (the model's input
// over the tile scale, so that a piece keeps its pixels), mapped back and merged by class with
// rotated NMS.
struct Tiling {
  int cols = 1, rows = 1, tw = 0, th = 0;
};
Tiling TilesFor(const CameraIntrinsics& cam, const detect::Detector& d, const ImitateConfig& c) {
  Tiling t{1, 1, cam.width, cam.height};
  if (c.tiles == "off") return t;
  const double full = std::min(static_cast<double>(d.input_width()) / cam.width,
                               static_cast<double>(d.input_height()) / cam.height);
  if (c.tiles == "auto" && full >= 0.8 * c.tile_scale) return t;
  t.tw = std::min(cam.width, static_cast<int>(std::lround(d.input_width() / c.tile_scale)));
  t.th = std::min(cam.height, static_cast<int>(std::lround(d.input_height() / c.tile_scale)));
  // At least a fifth of a tile overlaps its neighbour.
  t.cols = t.tw < cam.width ? static_cast<int>(std::ceil(cam.width / (0.8 * t.tw))) : 1;
  t.rows = t.th < cam.height ? static_cast<int>(std::ceil(cam.height / (0.8 * t.th))) : 1;
  return t;
}

std::vector<detect::Detection> DetectTiled(detect::Detector& det, const cv::Mat& bgr,
                                           const detect::DecodeOptions& decode, const Tiling& t) {
  const int cols = t.cols, rows = t.rows, tw = t.tw, th = t.th;
  if (cols * rows <= 1) return det.Detect(bgr, decode);
  const int w = bgr.cols, h = bgr.rows;
  // The whole frame too: what a tile cuts or sees at the wrong scale, it may still see.
  std::vector<detect::Detection> all = det.Detect(bgr, decode);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int x0 = cols == 1 ? 0 : (w - tw) * c / (cols - 1);
      const int y0 = rows == 1 ? 0 : (h - th) * r / (rows - 1);
      for (auto d : det.Detect(bgr(cv::Rect(x0, y0, tw, th)), decode)) {
        // A box cut by an inner tile edge is left to the tile that holds it whole.
        const double reach = 0.5 * std::hypot(d.box.width, d.box.height);
        const bool cut = (x0 > 0 && d.box.center.x() - reach < 1) ||
                         (y0 > 0 && d.box.center.y() - reach < 1) ||
                         (x0 + tw < w && d.box.center.x() + reach > tw - 2) ||
                         (y0 + th < h && d.box.center.y() + reach > th - 2);
        if (cut) continue;
        d.box.center += Eigen::Vector2d(x0, y0);
        all.push_back(d);
      }
    }
  std::vector<detect::Detection> out;
  std::vector<int> classes;
  for (const auto& d : all)
    if (std::find(classes.begin(), classes.end(), d.class_id) == classes.end())
      classes.push_back(d.class_id);
  for (const int c : classes) {
    std::vector<OrientedBox> boxes;
    std::vector<float> scores;
    std::vector<const detect::Detection*> of;
    for (const auto& d : all)
      if (d.class_id == c) {
        boxes.push_back(d.box);
        scores.push_back(d.confidence);
        of.push_back(&d);
      }
    for (const int k : detect::FastNmsRotated(boxes, scores, decode.iou))
      out.push_back(*of[static_cast<std::size_t>(k)]);
  }
  return out;
}

// The hand from the RGB-D foreground (trajectory/foreground.h). With HandSource::kForeground
// its points replace the hand's detections; with a model they are compared frame by frame
// (imitate/hand_agreement.csv) and a foreground that cannot be built is only a warning.
void HandFromForeground(const ImitateOptions& o, const recording::Recording& rec, HandSource source,
                        std::vector<trajectory::FrameDetections>& dets, ImitateResult* result) {
  if (source == HandSource::kObjects) return;
  const CameraIntrinsics& cam = rec.intrinsics.camera;
  const int n = static_cast<int>(rec.frames.size());
  const auto& names = result->names;
  // The pieces' boxes, which the foreground clears with foreground.ignore_piece_boxes (off by
  // default): every object but the fixtures and the large ones (a box's detection covers the
  // hand working inside it).
  const double max_piece_area = 0.02 * cam.width * cam.height;
  const auto piece_boxes = [&](int f) {
    std::vector<OrientedBox> boxes;
    for (const auto& d : dets[static_cast<std::size_t>(f)]) {
      if (d.class_id == 0) continue;
      const auto& name = names[static_cast<std::size_t>(d.class_id)];
      if (std::find(o.fixtures.begin(), o.fixtures.end(), name) != o.fixtures.end()) continue;
      if (d.box.width * d.box.height > max_piece_area) continue;
      boxes.push_back(d.box);
    }
    return boxes;
  };
  const auto frame_of = [&](int f) {
    const auto& fr = rec.frames[static_cast<std::size_t>(f)];
    return trajectory::RgbdFrame{recording::ReadColor(rec, fr),
                                 recording::ReadDepthMetres(rec, fr)};
  };
  const double fps = rec.fps() > 0 ? rec.fps() : 30.0;
  trajectory::ForegroundHandTrack fg;
  try {
    fg = trajectory::TrackHandByForeground(n, fps, frame_of, cam, o.config.foreground, piece_boxes,
                                           o.recording.string());
  } catch (const Error& e) {
    if (source == HandSource::kForeground) throw;
    log::Warn("imitate: no foreground hand to compare the hand model with: {}", e.what());
    return;
  }
  if (source == HandSource::kForeground) {
    result->hand_depth_m.assign(static_cast<std::size_t>(n),
                                std::numeric_limits<double>::quiet_NaN());
    for (int f = 0; f < n; ++f) {
      auto& fd = dets[static_cast<std::size_t>(f)];
      fd.erase(std::remove_if(fd.begin(), fd.end(), [](const auto& d) { return d.class_id == 0; }),
               fd.end());
      const trajectory::ArmRegion& a = fg.frames[static_cast<std::size_t>(f)];
      if (!a.found) continue;
      detect::Detection d;
      d.box = a.hand_box;
      d.class_id = 0;
      d.confidence = 1;
      fd.push_back(d);
      result->hand_depth_m[static_cast<std::size_t>(f)] =
          std::isfinite(a.hand_depth_m) ? a.hand_depth_m : 0.0;  // 0: no depth of its own
    }
    result->gate.tracked[0] = fg.arm_frames;
    result->gate.confident[0] = fg.arm_frames;
    log::Info(
        "imitate: hand from the foreground in {} of {} frames (static scene: {} frames at "
        "the start, {} at the end)",
        fg.arm_frames, n, fg.start_background_frames, fg.end_background_frames);
    return;
  }
  // A model: where it and the foreground agree.
  std::string csv = "frame,model_u,model_v,foreground_u,foreground_v,distance_px,agree\n";
  const auto num = [](double v) { return fmt::format("{:.2f}", v); };
  for (int f = 0; f < n; ++f) {
    const detect::Detection* m = nullptr;
    for (const auto& d : dets[static_cast<std::size_t>(f)])
      if (d.class_id == 0) m = &d;
    const trajectory::ArmRegion& a = fg.frames[static_cast<std::size_t>(f)];
    if (!m && !a.found) continue;
    ++result->hand_compared;
    double dist = -1;
    bool agree = false;
    if (m && a.found) {
      dist = (m->box.center - a.hand).norm();
      agree = dist <= std::max(0.5 * std::hypot(m->box.width, m->box.height), 0.03 * cam.width);
    }
    result->hand_disagreements += !agree;
    csv += fmt::format("{},{},{},{},{},{},{}\n", rec.frames[static_cast<std::size_t>(f)].index,
                       m ? num(m->box.center.x()) : "", m ? num(m->box.center.y()) : "",
                       a.found ? num(a.hand.x()) : "", a.found ? num(a.hand.y()) : "",
                       dist >= 0 ? num(dist) : "", agree ? 1 : 0);
  }
  fs::create_directories(o.out);
  WriteFileAtomic(o.out / "hand_agreement.csv", csv);
  if (result->hand_disagreements > 0)
    log::Warn("imitate: the hand model and the foreground disagree in {} of {} frames ({})",
              result->hand_disagreements, result->hand_compared,
              (o.out / "hand_agreement.csv").string());
}

// The approach direction (trajectory/table_plane.h): the config's axis, the robot's z when
// robot_from_camera is given, or the table's normal from the hand-free frames' depth; never one
// that points into the table.
// The static scene's depth: the per-pixel median of up to 8 of the hand-free frames at the
// start (foreground.background_s); `frames` the number used.
Image<float> StaticDepth(const ImitateOptions& o, const recording::Recording& rec, int* frames) {
  const int n = static_cast<int>(rec.frames.size());
  const double fps = rec.fps() > 0 ? rec.fps() : 30.0;
  const int span =
      std::clamp(static_cast<int>(std::lround(fps * o.config.foreground.background_s)), 1, n);
  std::vector<Image<float>> depths;
  for (int f = 0; f < span; f += std::max(1, span / 8))
    depths.push_back(recording::ReadDepthMetres(rec, rec.frames[static_cast<std::size_t>(f)]));
  *frames = static_cast<int>(depths.size());
  return trajectory::MedianDepth(depths);
}

void ApproachFromTable(const ImitateOptions& o, const recording::Recording& rec,
                       const Image<float>& static_depth, int static_frames, TaskModel* task) {
  const auto vec = [](const Eigen::Vector3d& v) {
    return fmt::format("[{:.3f}, {:.3f}, {:.3f}]", v.x(), v.y(), v.z());
  };
  const ImitateConfig& c = o.config;
  std::string why;
  try {
    const auto t = trajectory::FitTablePlane(static_depth, rec.intrinsics.camera, c.table,
                                             o.recording.string());
    task->table_found = true;
    task->table_normal_camera = t.normal;
    task->table_distance_m = t.distance_m;
    task->table_inlier_fraction = static_cast<double>(t.inliers) / t.points;
    task->table_frames = static_frames;
    log::Info(
        "imitate: table plane from {} hand-free frame(s): normal {} (camera frame), {:.3f} m "
        "from the camera, {:.0f}% of {} points within {:.0f} mm (rms {:.1f} mm)",
        static_frames, vec(t.normal), t.distance_m, 100.0 * t.inliers / t.points, t.points,
        1e3 * c.table.inlier_m, 1e3 * t.rms_m);
  } catch (const Error& e) {
    why = e.what();
  }
  if (c.approach_axis_given) {
    task->approach_axis = c.approach_axis.normalized();
    task->approach_source = "config";
  } else if (c.robot_from_camera_given) {
    task->approach_axis = Eigen::Vector3d::UnitZ();
    task->approach_source = "robot_z";
  } else if (task->table_found) {
    task->approach_axis = task->robot_from_camera.linear() * task->table_normal_camera;
    task->approach_source = "table_plane";
  } else {
    throw Error(fmt::format(
        "imitate: no approach direction: {}; give imitate.robot_from_camera (the camera's pose "
        "in the robot's base frame, 16 numbers row-major: the robot's z is then the approach) or "
        "imitate.approach_axis",
        why));
  }
  if (!task->table_found) {
    log::Warn("imitate: no table plane to check the approach axis against: {}", why);
    return;
  }
  const Eigen::Vector3d up = task->robot_from_camera.linear() * task->table_normal_camera;
  const double cosine = task->approach_axis.dot(up);
  const double degrees = std::acos(std::clamp(cosine, -1.0, 1.0)) * 180 / M_PI;
  if (c.table_check && cosine <= 0)
    throw Error(fmt::format(
        "imitate: the approach axis {} (robot frame, from {}) points into the table: the table's "
        "normal from the recording's depth is {} there, {:.0f} degrees apart, so the pre-grasp "
        "and pre-release poses would lie below the table; check imitate.robot_from_camera and "
        "imitate.approach_axis (imitate.table.check: false skips this)",
        vec(task->approach_axis), task->approach_source, vec(up), degrees));
  if (cosine < std::cos(30 * M_PI / 180))
    log::Warn("imitate: the approach axis {} is {:.0f} degrees from the table's normal {}",
              vec(task->approach_axis), degrees, vec(up));
}

}  // namespace

namespace {

// imitate's files in o.out: trajectories/*.csv, segmentation.json, task.json, summary.md,
// detection_rates.json and the plots.
void WriteImitationOutputs(const ImitateResult& r, const ImitateOptions& o, int n) {
  fs::create_directories(o.out / "trajectories");
  for (const auto& t : r.tracks)
    WriteFileAtomic(o.out / "trajectories" / (FileNameFor(t.name) + ".csv"),
                    trajectory::TrackCsv(t, r.times));
  WriteFileAtomic(o.out / "segmentation.json",
                  segmentation::SegmentationJson(r.segmentation, r.static_objects));
  WriteFileAtomic(o.out / "task.json", r.task.ToJson());
  std::string md = fmt::format(
      "# Imitation of {}\n\n{} frames at {:.1f} FPS; the hand from {}.\n\n"
      "| class | frames tracked | frames detected (>= {:.2f}) |\n|---|---|---|\n",
      o.recording.string(), n, r.task.fps, r.hand_source, o.config.confidence);
  for (std::size_t c = 0; c < r.names.size(); ++c)
    md += fmt::format("| {} | {} ({:.0f}%) | {} ({:.0f}%) |\n", r.names[c],
                      r.detections_per_class[c], 100.0 * r.detections_per_class[c] / n,
                      r.gate.confident[c], 100.0 * r.gate.confident[c] / n);
  if (r.hand_compared > 0)
    md +=
        fmt::format("\nHand model vs foreground: {} of {} frames disagree (hand_agreement.csv).\n",
                    r.hand_disagreements, r.hand_compared);
  md += "\n| # | skill | object | frames |\n|---|---|---|---|\n";
  int k = 0;
  for (const auto& st : r.segmentation.sequence)
    md += fmt::format("| {} | {} | {} | {}-{} |\n", ++k, st.skill, st.object, st.start, st.end);
  WriteFileAtomic(o.out / "summary.md", md);
  nlohmann::ordered_json rates;
  rates["frames"] = n;
  rates["hand_source"] = r.hand_source;
  rates["classes"] = nlohmann::ordered_json::array();
  for (std::size_t c = 0; c < r.names.size(); ++c) {
    int outliers = 0;  // detections its track refused as one-off jumps
    for (const auto& t : r.tracks)
      if (t.name == r.names[c]) outliers = t.outlier_frames;
    rates["classes"].push_back({{"name", r.names[c]},
                                {"frames_tracked", r.detections_per_class[c]},
                                {"frames_detected", r.gate.confident[c]},
                                {"rate", static_cast<double>(r.detections_per_class[c]) / n},
                                {"gate_rejected_frames", r.gate.rejected[c]},
                                {"restarts", r.gate.restarts[c]},
                                {"hand_rule_rejected", r.gate.hand_rejected[c]},
                                {"outlier_frames", outliers}});
  }
  if (r.hand_compared > 0)
    rates["hand_agreement"] = {{"frames_compared", r.hand_compared},
                               {"frames_disagreeing", r.hand_disagreements}};
  WriteFileAtomic(o.out / "detection_rates.json", rates.dump(2) + "\n");
  WriteImitationPlots(r, o.out);
}

// The classes of the imitation: the hand first, then the objects; where the hand comes from; and
// each detector class's place among them (0: the hand, -1: dropped).
struct ClassMap {
  HandSource source = HandSource::kModel;
  std::vector<std::string> names;
  std::vector<int> remap;
};

ClassMap MapClasses(const ImitateOptions& o, const std::vector<std::string>& object_names) {
  ClassMap m;
  const bool objects_have_hand =
      std::find(object_names.begin(), object_names.end(), o.hand_class) != object_names.end();
  if (o.hand == "auto" || (o.hand.empty() && !objects_have_hand))
    m.source = HandSource::kForeground;
  else if (o.hand == "none" || o.hand.empty())
    m.source = HandSource::kObjects;
  if (m.source == HandSource::kObjects && !objects_have_hand)
    throw Error(fmt::format(
        "--hand none takes the hand from the objects' class '{}', but {} has no such class "
        "(classes: {}); use --hand auto or a hand model",
        o.hand_class, o.detections.empty() ? o.objects_model.string() : "--names/--data",
        fmt::join(object_names, ", ")));
  m.names = {o.hand_class};
  for (const auto& name : object_names) {
    if (name == o.hand_class) {
      m.remap.push_back(m.source == HandSource::kObjects ? 0 : -1);
      continue;
    }
    m.remap.push_back(static_cast<int>(m.names.size()));
    m.names.push_back(name);
  }
  // Names become file names (trajectories/NAME.csv, plots): two must not share one.
  CheckFileNames(m.names, "imitate: class names");
  return m;
}

// Every frame's detections in the classes of `classes`: read from --detections, or found by the
// objects' model (tiled where the frames are larger than its input) and the hand model. Written
// to OUT/detections when a model found them.
std::vector<trajectory::FrameDetections> FindDetections(const ImitateOptions& o,
                                                        const recording::Recording& rec,
                                                        const ClassMap& classes,
                                                        std::optional<detect::Detector>& objects,
                                                        int object_classes) {
  const CameraIntrinsics& cam = rec.intrinsics.camera;
  const int n = static_cast<int>(rec.frames.size());
  std::vector<trajectory::FrameDetections> dets(static_cast<std::size_t>(n));
  const auto add = [&](int f, detect::Detection d, int cls) {
    if (cls < 0) return;
    d.class_id = cls;
    dets[static_cast<std::size_t>(f)].push_back(d);
  };
  std::optional<detect::Detector> hand_model;
  if (classes.source == HandSource::kModel) {
    hand_model.emplace(detect::Detector::Load(o.hand));
    const auto& hn = hand_model->names();
    if (std::find(hn.begin(), hn.end(), o.hand_class) == hn.end())
      throw Error(fmt::format("{}: no class '{}' among its names ({})", o.hand, o.hand_class,
                              fmt::join(hn, ", ")));
  }
  if (!o.detections.empty()) {
    for (int f = 0; f < n; ++f)
      for (const auto& d : detect::ReadObbPredictions(
               o.detections /
                   (recording::FrameName(rec.frames[static_cast<std::size_t>(f)].index) + ".txt"),
               cam.width, cam.height, object_classes, /*confidence_optional=*/true))
        add(f, d, classes.remap[static_cast<std::size_t>(d.class_id)]);
  }
  if (!objects && !hand_model) return dets;
  const ImitateConfig& cfg = o.config;
  detect::DecodeOptions decode;
  decode.conf = std::min(cfg.confidence, cfg.gate.floor_confidence);
  const Tiling tiles = objects ? TilesFor(cam, *objects, cfg) : Tiling{};
  if (tiles.cols * tiles.rows > 1)
    log::Info(
        "imitate: objects detected on {} x {} tiles of {}x{} in the {}x{} frames ({}x{} input)",
        tiles.cols, tiles.rows, tiles.tw, tiles.th, cam.width, cam.height, objects->input_width(),
        objects->input_height());
  const bool one_model = hand_model && objects &&
                         fs::weakly_canonical(o.objects_model) == fs::weakly_canonical(o.hand);
  const auto hand_id =
      hand_model ? std::find(hand_model->names().begin(), hand_model->names().end(), o.hand_class) -
                       hand_model->names().begin()
                 : -1;
  for (int f = 0; f < n; ++f) {
    const cv::Mat bgr = FrameBgr(rec, f);
    std::vector<detect::Detection> found;
    if (objects) found = DetectTiled(*objects, bgr, decode, tiles);
    for (const auto& d : found) add(f, d, classes.remap[static_cast<std::size_t>(d.class_id)]);
    if (hand_model)
      for (const auto& d : one_model ? found : hand_model->Detect(bgr, decode))
        if (d.class_id == hand_id) add(f, d, 0);
  }
  WriteDetections(o.out / "detections", rec, classes.names, dets, cam);
  return dets;
}

// One object at one place: where boxes of different classes overlap (probiou >= iou), the most
// confident stays (a resting octagon also seen as a weak cuboid must not restart the cuboid's
// track there). The hand's boxes take no part.
void KeepOneClassPerPlace(std::vector<trajectory::FrameDetections>& dets, double iou) {
  for (auto& fd : dets) {
    std::vector<OrientedBox> boxes;
    std::vector<float> scores;
    std::vector<std::size_t> index;
    for (std::size_t k = 0; k < fd.size(); ++k)
      if (fd[k].class_id != 0) {
        boxes.push_back(fd[k].box);
        scores.push_back(fd[k].confidence);
        index.push_back(k);
      }
    std::vector<bool> keep(fd.size(), true);
    for (std::size_t k : index) keep[k] = false;
    for (const int i : detect::FastNmsRotated(boxes, scores, iou))
      keep[index[static_cast<std::size_t>(i)]] = true;
    std::vector<detect::Detection> kept;
    for (std::size_t k = 0; k < fd.size(); ++k)
      if (keep[k]) kept.push_back(fd[k]);
    fd = std::move(kept);
  }
}

// One track per class through weak and missed detections; then, with the hand known (from the
// detections or the foreground), once more with the hand rule (a lost piece is re-found only
// where the hand has been).
std::vector<trajectory::FrameDetections> GateTracks(
    const ImitateOptions& o, const recording::Recording& rec, HandSource source,
    const std::vector<trajectory::FrameDetections>& raw, ImitateResult* result) {
  const ImitateConfig& cfg = o.config;
  const int classes = static_cast<int>(result->names.size());
  const int width = rec.intrinsics.camera.width;
  trajectory::GateOptions gate = cfg.gate;
  gate.start_confidence = std::max(gate.floor_confidence, cfg.confidence);
  auto dets = trajectory::GateDetections(raw, classes, width, gate, &result->gate);
  HandFromForeground(o, rec, source, dets, result);
  if (!gate.hand_rule) return dets;
  std::vector<std::optional<OrientedBox>> hand(dets.size());
  int seen = 0;
  for (std::size_t f = 0; f < dets.size(); ++f)
    for (const auto& d : dets[f])
      if (d.class_id == 0) {
        hand[f] = d.box;
        ++seen;
      }
  if (seen == 0) return dets;
  const trajectory::GateStats first = result->gate;
  auto gated = trajectory::GateDetections(raw, classes, width, gate, &result->gate, &hand, 0);
  for (std::size_t f = 0; f < dets.size(); ++f) {  // the hand as found above
    auto& g = gated[f];
    g.erase(std::remove_if(g.begin(), g.end(), [](const auto& d) { return d.class_id == 0; }),
            g.end());
    for (const auto& d : dets[f])
      if (d.class_id == 0) g.push_back(d);
  }
  result->gate.tracked[0] = first.tracked[0];
  result->gate.confident[0] = first.confident[0];
  return gated;
}

// Only classes seen at least once become tracks (the others are reported); the hand and every
// piece asked for must be seen. Returns the detections renumbered by track, and the tracks'
// classes and names.
struct TrackClasses {
  std::vector<trajectory::FrameDetections> detections;  // class_id: the track's index
  std::vector<int> class_of_track;
  std::vector<std::string> names;
};

TrackClasses SeenClasses(const ImitateOptions& o,
                         const std::vector<trajectory::FrameDetections>& dets,
                         ImitateResult* result) {
  const auto& names = result->names;
  result->detections_per_class.assign(names.size(), 0);
  for (const auto& fd : dets) {
    std::vector<bool> seen(names.size(), false);
    for (const auto& d : fd) seen[static_cast<std::size_t>(d.class_id)] = true;
    for (std::size_t c = 0; c < names.size(); ++c) result->detections_per_class[c] += seen[c];
  }
  if (result->detections_per_class[0] == 0)
    throw Error(
        fmt::format("{}: the hand ('{}') is never detected", o.recording.string(), o.hand_class));
  for (const auto& p : o.pieces) {
    const auto it = std::find(names.begin(), names.end(), p);
    if (it == names.end())
      throw Error(fmt::format("object '{}' is not a class of the detector", p));
    if (result->detections_per_class[static_cast<std::size_t>(it - names.begin())] == 0)
      throw Error(fmt::format("object '{}' is never detected in {}", p, o.recording.string()));
  }
  TrackClasses t;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (result->detections_per_class[c] == 0) {
      log::Warn("imitate: '{}' is never detected; left out", names[c]);
      continue;
    }
    t.class_of_track.push_back(static_cast<int>(c));
    t.names.push_back(names[c]);
  }
  t.detections.resize(dets.size());
  for (std::size_t f = 0; f < dets.size(); ++f)
    for (auto d : dets[f]) {
      const auto it = std::find(t.class_of_track.begin(), t.class_of_track.end(), d.class_id);
      if (it == t.class_of_track.end()) continue;
      d.class_id = static_cast<int>(it - t.class_of_track.begin());
      t.detections[f].push_back(d);
    }
  return t;
}

// The 3D tracks: sensor depth, the optional monocular depth model where the sensor has none,
// the foreground hand's own depth, and the static scene behind moving boxes.
std::vector<trajectory::Track> TracksInDepth(const ImitateOptions& o,
                                             const recording::Recording& rec, const TrackClasses& t,
                                             const ImitateResult& result,
                                             const Image<float>& static_depth) {
  const auto depth_of = [&](int f) {
    return recording::ReadDepthMetres(rec, rec.frames[static_cast<std::size_t>(f)]);
  };
  std::optional<trajectory::MonoDepthModel> mono;
  trajectory::ModelDepthOfFrame model_depth_of;
  int model_failures = 0;
  if (!o.config.depth_model.model.empty()) {
    mono.emplace(o.config.depth_model);
    model_depth_of = [&](int f, const Image<float>& sensor) {
      const auto& frame = rec.frames[static_cast<std::size_t>(f)];
      try {
        return mono->MetricDepth(recording::ReadColor(rec, frame), sensor);
      } catch (const Error& e) {  // e.g. too few valid depths to scale it: interpolate instead
        if (model_failures++ < 3) log::Warn("imitate: frame {}: {}", frame.index, e.what());
        return Image<float>();
      }
    };
  }
  std::vector<std::vector<double>> measured;  // by track: the foreground hand's own depth
  if (!result.hand_depth_m.empty() && !t.class_of_track.empty() && t.class_of_track[0] == 0)
    measured.push_back(result.hand_depth_m);
  auto tracks = trajectory::BuildTracks(
      t.names, t.detections, depth_of, rec.intrinsics.camera, result.times, o.config.tracks,
      model_depth_of, measured,
      o.config.tracks.background_margin_m > 0 ? static_depth : Image<float>());
  for (const auto& track : tracks)
    if (track.background_frames > 0)
      log::Info("imitate: {}: {} window depth(s) were the static scene behind the moving box",
                track.name, track.background_frames);
  for (const auto& track : tracks)
    if (track.outlier_frames > 0)
      log::Info("imitate: {}: {} detection(s) refused as one-off jumps (imitate.outliers)",
                track.name, track.outlier_frames);
  if (model_failures > 0)
    log::Warn("imitate: the depth model could not be scaled on {} frame(s)", model_failures);
  return tracks;
}

// The task's objects, given or every one that travels, segmented against the hand.
void SegmentPieces(const ImitateOptions& o, double fps, ImitateResult* result) {
  const int n = static_cast<int>(result->times.size());
  segmentation::Trajectory hand{result->tracks[0].name, result->tracks[0].smoothed, {}};
  for (const auto fill : result->tracks[0].fill)
    hand.valid.push_back(fill != trajectory::Fill::kBackfilled);
  std::vector<segmentation::Trajectory> moving;
  for (std::size_t k = 1; k < result->tracks.size(); ++k) {
    const auto& t = result->tracks[k];
    // Moved from where it was to somewhere else: the means of the first and the last tenth of
    // the frames apart (occlusion shifts a box's centre for a while, but it ends where it began).
    const int tenth = std::max(1, n / 10);
    const double travel =
        (t.smoothed.topRows(tenth).colwise().mean() - t.smoothed.bottomRows(tenth).colwise().mean())
            .norm();
    const bool fixture =
        std::find(o.fixtures.begin(), o.fixtures.end(), t.name) != o.fixtures.end();
    const bool wanted = !fixture && (o.pieces.empty() ? travel >= o.config.min_travel_m
                                                      : std::find(o.pieces.begin(), o.pieces.end(),
                                                                  t.name) != o.pieces.end());
    if (wanted)
      moving.push_back({t.name, t.smoothed, {}});
    else
      result->static_objects.push_back(t.name);
  }
  if (moving.empty())
    throw Error("imitate: no detected object moves; nothing was picked and placed");
  result->segmentation =
      segmentation::Segment(hand, moving, segmentation::AtFrameRate(o.config.segment, fps));
}

// The task model's actions (robot frame): per piece grasped and released, the grasp and release
// poses with their box angles, the pre/post poses along the approach axis and the reach and
// move DMPs.
void BuildActions(const ImitateOptions& o, const TrackClasses& t, ImitateResult* result) {
  const int n = static_cast<int>(result->times.size());
  TaskModel& task = result->task;
  const Pose& rc = task.robot_from_camera;
  Eigen::MatrixXd hand_robot(n, 3);
  for (int f = 0; f < n; ++f)
    hand_robot.row(f) = Robot(rc, result->tracks[0].smoothed, f).transpose();
  const auto track_of = [&](const std::string& name) -> const trajectory::Track& {
    for (const auto& track : result->tracks)
      if (track.name == name) return track;
    throw Error("imitate: no track " + name);
  };
  const auto box_angle = [&](int track_class, int frame) {
    for (int d = 0; d <= 15; ++d)
      for (int f : {frame - d, frame + d}) {
        if (f < 0 || f >= n) continue;
        for (const auto& det : t.detections[static_cast<std::size_t>(f)])
          if (det.class_id == track_class) return det.box.angle_rad;
      }
    return 0.0;
  };
  int reach_start = 0;
  for (const auto& s : result->segmentation.objects) {
    if (s.release <= s.grasp) {
      // No carry between grasp and release: not a pick-and-place the robot can repeat (its
      // reach and move DMPs would be fitted to no motion); segmentation.json keeps what was found.
      log::Warn(
          "imitate: '{}': grasp and release at frames {} and {}, no carry between them: left out "
          "of the task",
          s.name, s.grasp, s.release);
      continue;
    }
    Action a;
    a.object = s.name;
    for (const auto& st : result->segmentation.sequence)
      if (st.skill == "reach" && st.object == s.name) reach_start = st.start;
    a.reach_start_frame = reach_start;
    a.grasp_frame = s.grasp;
    a.release_frame = s.release;
    a.grasp_time_s = result->times[static_cast<std::size_t>(s.grasp)];
    a.release_time_s = result->times[static_cast<std::size_t>(s.release)];
    a.grasp = hand_robot.row(s.grasp).transpose();
    a.release = hand_robot.row(s.release).transpose();
    a.object_initial = rc * s.initial;
    a.object_final = rc * s.final;
    const auto& tr = track_of(s.name);
    a.grasp_angle_rad = box_angle(tr.class_id, s.grasp);
    a.release_angle_rad = box_angle(tr.class_id, s.release);
    const Eigen::Vector3d up = task.approach_axis * task.approach_offset_m;
    a.pre_grasp = a.grasp + up;
    a.post_grasp = a.grasp + up;
    a.pre_release = a.release + up;
    a.post_release = a.release + up;
    const auto fit = [&](int from, int to) {
      if (to - from < 2) to = std::min(n - 1, from + 2);
      std::vector<double> times(result->times.begin() + from, result->times.begin() + to + 1);
      return dmp::Dmp::Fit(times, hand_robot.middleRows(from, to - from + 1), o.config.dmp);
    };
    a.reach = fit(reach_start, s.grasp);
    a.move = fit(s.grasp, s.release);
    task.actions.push_back(std::move(a));
  }
}

}  // namespace

ImitateResult RunImitation(const ImitateOptions& o) {
  const recording::Recording rec = recording::OpenRecording(o.recording);
  const int n = static_cast<int>(rec.frames.size());
  ImitateResult result;
  for (const auto& f : rec.frames) {
    result.times.push_back(f.timestamp_s - rec.frames[0].timestamp_s);
    result.frame_indices.push_back(f.index);
  }

  // Class names: hand first, then the objects. The objects' own names decide whether they carry
  // the hand.
  std::optional<detect::Detector> objects;
  std::vector<std::string> object_names = o.names;
  if (!o.detections.empty()) {
    if (o.names.empty()) throw UsageError("--detections needs the class names (--names or --data)");
  } else {
    if (o.objects_model.empty()) throw UsageError("give --objects (an ONNX model) or --detections");
    objects.emplace(detect::Detector::Load(o.objects_model));
    object_names = objects->names();
  }
  const ClassMap classes = MapClasses(o, object_names);
  result.hand_source = classes.source == HandSource::kForeground ? "foreground"
                       : classes.source == HandSource::kModel    ? "model"
                                                                 : "detections";
  result.names = classes.names;

  std::vector<trajectory::FrameDetections> dets =
      FindDetections(o, rec, classes, objects, static_cast<int>(object_names.size()));
  if (o.drop_detections > 0) dets = trajectory::DropDetections(dets, o.drop_detections, o.seed);
  if (o.config.cross_class_iou < 1) KeepOneClassPerPlace(dets, o.config.cross_class_iou);
  dets = GateTracks(o, rec, classes.source, dets, &result);
  const TrackClasses tracked = SeenClasses(o, dets, &result);
  int static_frames = 0;
  const Image<float> static_depth = StaticDepth(o, rec, &static_frames);
  result.tracks = TracksInDepth(o, rec, tracked, result, static_depth);
  SegmentPieces(o, rec.fps(), &result);

  // Skills and the task model (robot frame).
  TaskModel& task = result.task;
  task.recording = o.recording.string();
  task.fps = rec.fps();
  task.robot_from_camera = o.config.robot_from_camera;
  task.approach_offset_m = o.config.approach_offset_m;
  ApproachFromTable(o, rec, static_depth, static_frames, &task);
  BuildActions(o, tracked, &result);

  WriteImitationOutputs(result, o, n);
  return result;
}

namespace {

// The order and each piece's grasp and release errors against truth/events.json.
TruthComparison CompareEvents(const ImitateResult& result, const fs::path& events_json) {
  nlohmann::json ev;
  try {
    ev = nlohmann::json::parse(ReadFile(events_json));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", events_json.string(), e.what()));
  }
  if (!ev.contains("pieces") || !ev["pieces"].is_array())
    throw Error(fmt::format("{}: missing 'pieces'", events_json.string()));
  TruthComparison c;
  for (const auto& a : result.task.actions) c.found_order.push_back(a.object);
  for (std::size_t i = 0; i < ev["pieces"].size(); ++i) {
    const auto& p = ev["pieces"][i];
    const auto need = [&](const char* key, bool text) {
      // A frame number is a whole number from 0 (get<int>() of 1e300 would be undefined).
      if (!p.is_object() || !p.contains(key) ||
          (text ? !p[key].is_string()
                : !p[key].is_number_integer() || p[key].get<std::int64_t>() < 0 ||
                      p[key].get<std::int64_t>() > 1000000000))
        throw Error(fmt::format("{}: pieces[{}]: '{}' must be {}", events_json.string(), i, key,
                                text ? "a name" : "a frame number"));
    };
    need("name", true);
    need("grasp_frame", false);
    need("release_frame", false);
    TruthComparison::Piece piece;
    piece.name = p.at("name").get<std::string>();
    c.true_order.push_back(piece.name);
    for (const auto& a : result.task.actions) {
      if (a.object != piece.name) continue;
      piece.found = true;
      piece.grasp_error = a.grasp_frame - p.at("grasp_frame").get<int>();
      piece.release_error = a.release_frame - p.at("release_frame").get<int>();
      c.max_grasp_error = std::max(c.max_grasp_error, std::abs(piece.grasp_error));
      c.max_release_error = std::max(c.max_release_error, std::abs(piece.release_error));
    }
    c.pieces.push_back(piece);
  }
  c.order_correct = c.found_order == c.true_order;
  return c;
}

// Coverage: frames with a track among those where the truth (truth/visibility) shows half of the
// piece or more.
void AddCoverage(const ImitateResult& result, const fs::path& truth, TruthComparison* comparison) {
  TruthComparison& c = *comparison;
  const auto track_of = [&](const std::string& name) -> const trajectory::Track* {
    for (const auto& t : result.tracks)
      if (t.name == name) return &t;
    return nullptr;
  };
  for (auto& piece : c.pieces) {
    const auto it = std::find(result.names.begin(), result.names.end(), piece.name);
    if (it != result.names.end()) {
      const auto k = static_cast<std::size_t>(it - result.names.begin());
      piece.tracked_frames = result.detections_per_class[k];
      piece.detected_frames = result.gate.confident[k];
    }
  }
  if (fs::is_directory(truth / "visibility")) {
    for (auto& piece : c.pieces) piece.visible_frames = 0;
    for (std::size_t f = 0; f < result.frame_indices.size(); ++f) {
      const fs::path file =
          truth / "visibility" / (recording::FrameName(result.frame_indices[f]) + ".csv");
      if (!fs::exists(file)) continue;
      std::istringstream in(ReadFile(file));
      std::string line;
      std::getline(in, line);  // header
      for (int no = 2; std::getline(in, line); ++no) {
        std::vector<std::string> cells;
        std::stringstream ls(line);
        for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
        if (cells.size() != 4)
          throw Error(fmt::format("{}:{}: expected instance,name,visible_px,amodal_px, got '{}'",
                                  file.string(), no, line));
        const std::string where = fmt::format("{}:{}", file.string(), no);
        const double visible = ParseNumber(cells[2], where + ": visible_px");
        const double amodal = ParseNumber(cells[3], where + ": amodal_px");
        if (!(amodal > 0) || visible < 0.5 * amodal) continue;
        for (auto& piece : c.pieces) {
          if (piece.name != cells[1]) continue;
          ++piece.visible_frames;
          const auto* t = track_of(piece.name);
          piece.tracked_visible_frames +=
              t && std::isfinite(t->pixel(static_cast<long>(f), 0)) ? 1 : 0;
        }
      }
    }
    for (const auto& piece : c.pieces)
      if (piece.visible_frames > 0) {
        const double cov = static_cast<double>(piece.tracked_visible_frames) / piece.visible_frames;
        c.min_coverage = c.min_coverage < 0 ? cov : std::min(c.min_coverage, cov);
      }
  }
}

// The hand: the smoothed track against the palm centre (truth/hand.csv), where the truth labels
// show the hand.
void CompareHand(const ImitateResult& result, const fs::path& truth, TruthComparison* comparison) {
  TruthComparison& c = *comparison;
  const fs::path hand_csv = truth / "hand.csv", data_yaml = truth / "data.yaml";
  if (fs::exists(hand_csv) && fs::exists(data_yaml) && !result.tracks.empty()) {
    const auto truth_names = detect::ReadDataYaml(data_yaml, "").names;
    const auto hit = std::find(truth_names.begin(), truth_names.end(), "hand");
    std::istringstream in(ReadFile(hand_csv));
    std::string line;
    std::getline(in, line);
    std::map<int, Eigen::Vector3d> palm;
    int line_no = 1;
    while (std::getline(in, line)) {
      ++line_no;
      std::vector<std::string> cells;
      std::stringstream ls(line);
      for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
      if (cells.size() >= 6 && cells[2] == "1") {
        const std::string where = fmt::format("{}:{}", hand_csv.string(), line_no);
        palm[static_cast<int>(ParseInteger(cells[0], where + ": frame", 0, 1 << 30))] = {
            ParseNumber(cells[3], where + ": x"), ParseNumber(cells[4], where + ": y"),
            ParseNumber(cells[5], where + ": z")};
      }
    }
    std::vector<double> err;
    for (std::size_t f = 0; f < result.frame_indices.size(); ++f) {
      const int index = result.frame_indices[f];
      const auto p = palm.find(index);
      if (p == palm.end() || hit == truth_names.end()) continue;
      const fs::path labels = truth / "labels" / (recording::FrameName(index) + ".txt");
      if (!fs::exists(labels)) continue;
      const auto boxes = detect::ReadObbCorners(labels, static_cast<int>(truth_names.size()));
      if (std::none_of(boxes.begin(), boxes.end(), [&](const detect::LabelCorners& b) {
            return b.class_id == hit - truth_names.begin();
          }))
        continue;
      err.push_back(
          (result.tracks[0].smoothed.row(static_cast<long>(f)).transpose() - p->second).norm());
    }
    if (!err.empty()) {
      std::nth_element(err.begin(), err.begin() + static_cast<long>(err.size() / 2), err.end());
      c.hand_median_error_m = err[err.size() / 2];
      c.hand_frames_compared = static_cast<int>(err.size());
    }
  }
}

}  // namespace

TruthComparison CompareWithTruth(const ImitateResult& result, const fs::path& events_json) {
  TruthComparison c = CompareEvents(result, events_json);
  const fs::path truth = events_json.parent_path();
  AddCoverage(result, truth, &c);
  CompareHand(result, truth, &c);
  return c;
}

std::string TruthComparisonJson(const TruthComparison& c) {
  nlohmann::ordered_json j;
  j["order_correct"] = c.order_correct;
  j["true_order"] = c.true_order;
  j["found_order"] = c.found_order;
  j["max_grasp_error_frames"] = c.max_grasp_error;
  j["max_release_error_frames"] = c.max_release_error;
  j["min_coverage"] = c.min_coverage;
  j["hand_median_error_m"] = c.hand_median_error_m;
  j["hand_frames_compared"] = c.hand_frames_compared;
  j["pieces"] = nlohmann::ordered_json::array();
  for (const auto& p : c.pieces)
    j["pieces"].push_back({{"name", p.name},
                           {"found", p.found},
                           {"grasp_error_frames", p.grasp_error},
                           {"release_error_frames", p.release_error},
                           {"frames_tracked", p.tracked_frames},
                           {"frames_detected", p.detected_frames},
                           {"frames_half_visible", p.visible_frames},
                           {"frames_half_visible_tracked", p.tracked_visible_frames}});
  return j.dump(2) + "\n";
}

TruthComparison WriteTruthEvaluation(const ImitateResult& result, const fs::path& events_json,
                                     const fs::path& dir) {
  const TruthComparison c = CompareWithTruth(result, events_json);
  WriteFileAtomic(dir / "evaluation.json", TruthComparisonJson(c));
  return c;
}

}  // namespace cad2skill::task
