#include "task/imitate.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/io.h"
#include "core/log.h"
#include "detect/dataset.h"
#include "detect/detector.h"
#include "recording/recording.h"
#include "task/plots.h"

namespace cad2skill::task {
namespace fs = std::filesystem;

ImitateConfig ReadImitateConfig(ConfigNode& root) {
  ImitateConfig c;
  auto n = root.Map("imitate");
  std::vector<double> m(16, 0.0);
  for (int i = 0; i < 4; ++i) m[static_cast<std::size_t>(i * 5)] = 1;
  n.Read("robot_from_camera", &m, 16, Range::Any());
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k)
      c.robot_from_camera.matrix()(r, k) = m[static_cast<std::size_t>(r * 4 + k)];
  std::vector<double> axis = {0, 0, 1};
  n.Read("approach_axis", &axis, 3, Range::Any());
  c.approach_axis = Eigen::Vector3d(axis[0], axis[1], axis[2]);
  if (c.approach_axis.norm() < 1e-9) n.Fail("approach_axis", "must not be zero");
  n.Read("approach_offset_m", &c.approach_offset_m, Range::NonNegative());
  {
    auto k = n.Map("kalman");
    k.Read("process_accel_mps2", &c.tracks.kalman.process_accel_mps2, Range::Positive());
    k.Read("measurement_sigma_m", &c.tracks.kalman.measurement_sigma_m, Range::Positive());
    k.Finish();
  }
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
  {
    auto r = n.Map("release");
    r.Read("hand_search_frames", &c.segment.hand_search_frames, Range::Closed(1, 100000));
    r.Read("hand_lag_frames", &c.segment.hand_lag_frames, Range::Closed(0, 100000));
    r.Read("hand_tolerance_m", &c.segment.hand_tolerance_m, Range::Positive());
    r.Finish();
  }
  {
    auto d = n.Map("dmp");
    d.Read("basis", &c.dmp.basis, Range::Closed(1, 1000));
    d.Read("ridge", &c.dmp.ridge, Range::NonNegative());
    d.Read("alpha_y", &c.dmp.alpha_y, Range::Positive());
    d.Read("beta_y", &c.dmp.beta_y, Range::Positive());
    d.Finish();
  }
  n.Read("min_travel_m", &c.min_travel_m, Range::NonNegative());
  double conf = c.confidence;
  n.Read("confidence", &conf, Range::Closed(0, 1));
  c.confidence = static_cast<float>(conf);
  n.Finish();
  return c;
}

ImitateConfig LoadImitateConfig(const fs::path& file, const std::vector<std::string>& overrides) {
  ConfigDocument doc = ConfigDocument::LoadFile(file, overrides);
  ConfigNode root = doc.Root();
  ImitateConfig c = ReadImitateConfig(root);
  root.Finish();
  doc.ThrowIfErrors();
  return c;
}

namespace {

// One YOLO-OBB line, normalised corners, with or without a confidence.
std::vector<detect::Detection> ReadLabelFile(const fs::path& file, int w, int h, int classes) {
  std::vector<detect::Detection> out;
  if (!fs::exists(file)) return out;
  std::istringstream in(ReadFile(file));
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    std::istringstream ls(line);
    std::vector<double> v;
    for (double x; ls >> x;) v.push_back(x);
    if (v.empty()) continue;
    if ((v.size() != 9 && v.size() != 10) ||
        !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); }))
      throw Error(fmt::format("{}:{}: expected 'class x1 y1 ... x4 y4 [conf]', got '{}'",
                              file.string(), no, line));
    const int cls = static_cast<int>(v[0]);
    if (cls < 0 || cls >= classes || cls != v[0])
      throw Error(fmt::format("{}:{}: class {} is not one of the {} names", file.string(), no, v[0],
                              classes));
    std::array<Eigen::Vector2d, 4> corners;
    for (int k = 0; k < 4; ++k)
      corners[static_cast<std::size_t>(k)] = {v[1 + 2 * k] * w, v[2 + 2 * k] * h};
    detect::Detection d;
    d.box = detect::BoxFromCorners(corners);
    d.class_id = cls;
    d.confidence = v.size() == 10 ? static_cast<float>(v[9]) : 1.0f;
    out.push_back(d);
  }
  return out;
}

cv::Mat ToBgr(const Image<std::uint8_t>& rgb) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(rgb.height(), rgb.width(), CV_8UC3, const_cast<std::uint8_t*>(rgb.data())),
               bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

Eigen::Vector3d Robot(const Pose& robot_from_camera, const Eigen::MatrixXd& m, int row) {
  return robot_from_camera * Eigen::Vector3d(m.row(row).transpose());
}

}  // namespace

ImitateResult RunImitation(const ImitateOptions& o) {
  const recording::Recording rec = recording::OpenRecording(o.recording);
  const CameraIntrinsics& cam = rec.intrinsics.camera;
  const int n = static_cast<int>(rec.frames.size());
  ImitateResult result;
  for (const auto& f : rec.frames)
    result.times.push_back(f.timestamp_s - rec.frames[0].timestamp_s);

  // Class names: hand first, then the objects.
  std::vector<std::string> names = {o.hand_class};
  std::vector<trajectory::FrameDetections> dets(static_cast<std::size_t>(n));
  if (!o.detections.empty()) {
    if (o.names.empty()) throw UsageError("--detections needs the class names (--names or --data)");
    const auto hand_it = std::find(o.names.begin(), o.names.end(), o.hand_class);
    if (hand_it == o.names.end())
      throw Error(fmt::format("the hand class '{}' is not among the names", o.hand_class));
    std::vector<int> remap(o.names.size(), -1);
    remap[static_cast<std::size_t>(hand_it - o.names.begin())] = 0;
    for (std::size_t c = 0; c < o.names.size(); ++c) {
      if (o.names[c] == o.hand_class) continue;
      remap[c] = static_cast<int>(names.size());
      names.push_back(o.names[c]);
    }
    for (int f = 0; f < n; ++f) {
      for (auto d : ReadLabelFile(
               o.detections /
                   (recording::FrameName(rec.frames[static_cast<std::size_t>(f)].index) + ".txt"),
               cam.width, cam.height, static_cast<int>(o.names.size()))) {
        d.class_id = remap[static_cast<std::size_t>(d.class_id)];
        dets[static_cast<std::size_t>(f)].push_back(d);
      }
    }
  } else {
    if (o.objects_model.empty() || o.hand_model.empty())
      throw UsageError("give --objects and --hand models, or --detections");
    detect::Detector objects = detect::Detector::Load(o.objects_model);
    detect::Detector hand = detect::Detector::Load(o.hand_model);
    // One model for both (a detector trained with a hand class): run it once per frame.
    const bool one_model =
        fs::weakly_canonical(o.objects_model) == fs::weakly_canonical(o.hand_model);
    const auto& hn = hand.names();
    const auto hand_id = std::find(hn.begin(), hn.end(), o.hand_class) - hn.begin();
    if (hand_id == static_cast<long>(hn.size()))
      throw Error(
          fmt::format("{}: no class '{}' among its names", o.hand_model.string(), o.hand_class));
    std::vector<int> remap;
    for (const auto& name : objects.names()) {
      if (name == o.hand_class) {
        remap.push_back(-1);
        continue;
      }
      remap.push_back(static_cast<int>(names.size()));
      names.push_back(name);
    }
    detect::DecodeOptions decode;
    decode.conf = o.config.confidence;
    for (int f = 0; f < n; ++f) {
      const cv::Mat bgr = ToBgr(recording::ReadColor(rec, rec.frames[static_cast<std::size_t>(f)]));
      const std::vector<detect::Detection> found = objects.Detect(bgr, decode);
      for (auto d : one_model ? found : hand.Detect(bgr, decode))
        if (d.class_id == hand_id) {
          d.class_id = 0;
          dets[static_cast<std::size_t>(f)].push_back(d);
        }
      for (auto d : found) {
        const int c = remap[static_cast<std::size_t>(d.class_id)];
        if (c < 0) continue;
        d.class_id = c;
        dets[static_cast<std::size_t>(f)].push_back(d);
      }
    }
  }
  if (o.drop_detections > 0) dets = trajectory::DropDetections(dets, o.drop_detections, o.seed);
  // Only classes seen at least once become tracks (the others are reported).
  result.detections_per_class.assign(names.size(), 0);
  for (const auto& fd : dets) {
    std::vector<bool> seen(names.size(), false);
    for (const auto& d : fd) seen[static_cast<std::size_t>(d.class_id)] = true;
    for (std::size_t c = 0; c < names.size(); ++c) result.detections_per_class[c] += seen[c];
  }
  if (result.detections_per_class[0] == 0)
    throw Error(
        fmt::format("{}: the hand ('{}') is never detected", o.recording.string(), o.hand_class));
  for (const auto& p : o.pieces) {
    const auto it = std::find(names.begin(), names.end(), p);
    if (it == names.end())
      throw Error(fmt::format("object '{}' is not a class of the detector", p));
    if (result.detections_per_class[static_cast<std::size_t>(it - names.begin())] == 0)
      throw Error(fmt::format("object '{}' is never detected in {}", p, o.recording.string()));
  }
  std::vector<std::string> track_names;
  std::vector<int> class_of_track;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (result.detections_per_class[c] == 0) {
      log::Warn("imitate: '{}' is never detected; left out", names[c]);
      continue;
    }
    class_of_track.push_back(static_cast<int>(c));
    track_names.push_back(names[c]);
  }
  std::vector<trajectory::FrameDetections> compact(dets.size());
  for (std::size_t f = 0; f < dets.size(); ++f)
    for (auto d : dets[f]) {
      const auto it = std::find(class_of_track.begin(), class_of_track.end(), d.class_id);
      if (it == class_of_track.end()) continue;
      d.class_id = static_cast<int>(it - class_of_track.begin());
      compact[f].push_back(d);
    }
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
  result.tracks = trajectory::BuildTracks(track_names, compact, depth_of, cam, result.times,
                                          o.config.tracks, model_depth_of);
  if (model_failures > 0)
    log::Warn("imitate: the depth model could not be scaled on {} frame(s)", model_failures);

  // The task's objects: given, or every one that travels.
  segmentation::Trajectory hand{result.tracks[0].name, result.tracks[0].smoothed, {}};
  for (const auto fill : result.tracks[0].fill)
    hand.valid.push_back(fill != trajectory::Fill::kBackfilled);
  std::vector<segmentation::Trajectory> moving;
  for (std::size_t k = 1; k < result.tracks.size(); ++k) {
    const auto& t = result.tracks[k];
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
      result.static_objects.push_back(t.name);
  }
  if (moving.empty())
    throw Error("imitate: no detected object moves; nothing was picked and placed");
  segmentation::SegmentOptions seg_options = o.config.segment;
  if (const double fps = rec.fps(); fps > 0) {  // the frame counts are for 30 FPS
    const auto scale = [&](int frames) {
      return std::max(1, static_cast<int>(std::lround(frames * fps / 30.0)));
    };
    seg_options.hand_search_frames = scale(seg_options.hand_search_frames);
    seg_options.hand_lag_frames = scale(seg_options.hand_lag_frames);
  }
  result.segmentation = segmentation::Segment(hand, moving, seg_options);

  // Skills and the task model (robot frame).
  TaskModel& task = result.task;
  task.recording = o.recording.string();
  task.fps = rec.fps();
  task.robot_from_camera = o.config.robot_from_camera;
  task.approach_axis = o.config.approach_axis.normalized();
  task.approach_offset_m = o.config.approach_offset_m;
  const Pose& rc = task.robot_from_camera;
  Eigen::MatrixXd hand_robot(n, 3);
  for (int f = 0; f < n; ++f)
    hand_robot.row(f) = Robot(rc, result.tracks[0].smoothed, f).transpose();
  const auto track_of = [&](const std::string& name) -> const trajectory::Track& {
    for (const auto& t : result.tracks)
      if (t.name == name) return t;
    throw Error("imitate: no track " + name);
  };
  const auto box_angle = [&](int track_class, int frame) {
    for (int d = 0; d <= 15; ++d)
      for (int f : {frame - d, frame + d}) {
        if (f < 0 || f >= n) continue;
        for (const auto& det : compact[static_cast<std::size_t>(f)])
          if (det.class_id == track_class) return det.box.angle_rad;
      }
    return 0.0;
  };
  int reach_start = 0;
  for (const auto& s : result.segmentation.objects) {
    Action a;
    a.object = s.name;
    const auto& steps = result.segmentation.sequence;
    for (const auto& st : steps)
      if (st.skill == "reach" && st.object == s.name) reach_start = st.start;
    a.reach_start_frame = reach_start;
    a.grasp_frame = s.grasp;
    a.release_frame = s.release;
    a.grasp_time_s = result.times[static_cast<std::size_t>(s.grasp)];
    a.release_time_s = result.times[static_cast<std::size_t>(s.release)];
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
      std::vector<double> t(result.times.begin() + from, result.times.begin() + to + 1);
      return dmp::Dmp::Fit(t, hand_robot.middleRows(from, to - from + 1), o.config.dmp);
    };
    a.reach = fit(reach_start, s.grasp);
    a.move = fit(s.grasp, s.release);
    task.actions.push_back(std::move(a));
  }

  // Files.
  fs::create_directories(o.out / "trajectories");
  for (const auto& t : result.tracks)
    WriteFileAtomic(o.out / "trajectories" / (t.name + ".csv"),
                    trajectory::TrackCsv(t, result.times));
  nlohmann::ordered_json seg;
  seg["order"] = nlohmann::ordered_json::array();
  for (const auto& s : result.segmentation.objects) {
    seg["order"].push_back(s.name);
    seg["objects"][s.name] = {{"grasp_frame", s.grasp},
                              {"release_frame", s.release},
                              {"release_mixture_frame", s.release_mixture},
                              {"release_from_hand", s.release_from_hand},
                              {"grasp_distance_m", s.grasp_distance_m},
                              {"component", s.component}};
  }
  seg["static_objects"] = result.static_objects;
  seg["sequence"] = nlohmann::ordered_json::array();
  for (const auto& st : result.segmentation.sequence)
    seg["sequence"].push_back(
        {{"skill", st.skill}, {"object", st.object}, {"start", st.start}, {"end", st.end}});
  WriteFileAtomic(o.out / "segmentation.json", seg.dump(2) + "\n");
  WriteFileAtomic(o.out / "task.json", task.ToJson());
  std::string md = fmt::format(
      "# Imitation of {}\n\n{} frames at {:.1f} FPS.\n\n| class | frames detected |\n|---|---|\n",
      o.recording.string(), n, task.fps);
  for (std::size_t c = 0; c < names.size(); ++c)
    md += fmt::format("| {} | {} ({:.0f}%) |\n", names[c], result.detections_per_class[c],
                      100.0 * result.detections_per_class[c] / n);
  md += "\n| # | skill | object | frames |\n|---|---|---|---|\n";
  int k = 0;
  for (const auto& st : result.segmentation.sequence)
    md += fmt::format("| {} | {} | {} | {}-{} |\n", ++k, st.skill, st.object, st.start, st.end);
  WriteFileAtomic(o.out / "summary.md", md);
  nlohmann::ordered_json rates;
  rates["frames"] = n;
  rates["classes"] = nlohmann::ordered_json::array();
  for (std::size_t c = 0; c < names.size(); ++c)
    rates["classes"].push_back({{"name", names[c]},
                                {"frames_detected", result.detections_per_class[c]},
                                {"rate", static_cast<double>(result.detections_per_class[c]) / n}});
  WriteFileAtomic(o.out / "detection_rates.json", rates.dump(2) + "\n");
  WriteImitationPlots(result, o.out);
  return result;
}

TruthComparison CompareWithTruth(const ImitateResult& result, const fs::path& events_json) {
  nlohmann::json ev;
  try {
    ev = nlohmann::json::parse(ReadFile(events_json));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", events_json.string(), e.what()));
  }
  if (!ev.contains("pieces") || !ev["pieces"].is_array())
    throw Error(fmt::format("{}: missing 'pieces'", events_json.string()));
  TruthComparison c;
  for (const auto& a : result.task.actions) c.found_order.push_back(a.object);
  for (const auto& p : ev["pieces"]) {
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

std::string TruthComparisonJson(const TruthComparison& c) {
  nlohmann::ordered_json j;
  j["order_correct"] = c.order_correct;
  j["true_order"] = c.true_order;
  j["found_order"] = c.found_order;
  j["max_grasp_error_frames"] = c.max_grasp_error;
  j["max_release_error_frames"] = c.max_release_error;
  j["pieces"] = nlohmann::ordered_json::array();
  for (const auto& p : c.pieces)
    j["pieces"].push_back({{"name", p.name},
                           {"found", p.found},
                           {"grasp_error_frames", p.grasp_error},
                           {"release_error_frames", p.release_error}});
  return j.dump(2) + "\n";
}

}  // namespace cad2skill::task
