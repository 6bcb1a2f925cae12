#include "trajectory/tracks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/io.h"
#include "core/rng.h"

namespace cad2skill::trajectory {

const char* FillName(Fill f) {
  switch (f) {
    case Fill::kMeasured:
      return "measured";
    case Fill::kDepthInterpolated:
      return "depth_interpolated";
    case Fill::kCarriedForward:
      return "carried_forward";
    case Fill::kBackfilled:
      return "backfilled";
    case Fill::kDepthModel:
      return "depth_model";
    case Fill::kOutlier:
      return "outlier";
  }
  return "?";
}

double WindowMedianDepth(const Image<float>& depth, double u, double v, int half,
                         double* valid_fraction) {
  const int cx = static_cast<int>(std::lround(u)), cy = static_cast<int>(std::lround(v));
  std::vector<float> values;
  int pixels = 0;
  for (int y = std::max(0, cy - half); y <= std::min(depth.height() - 1, cy + half); ++y)
    for (int x = std::max(0, cx - half); x <= std::min(depth.width() - 1, cx + half); ++x) {
      const float z = depth.at(x, y);
      ++pixels;
      if (z > 0 && std::isfinite(z)) values.push_back(z);
    }
  if (valid_fraction)
    *valid_fraction = pixels > 0 ? static_cast<double>(values.size()) / pixels : 0.0;
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t m = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(m), values.end());
  if (values.size() % 2 == 1) return values[m];
  const float hi = values[m];
  const float lo = *std::max_element(values.begin(), values.begin() + static_cast<long>(m));
  return 0.5 * (lo + hi);
}

std::vector<int> OneOffJumps(const Eigen::MatrixXd& positions, double radius_m, int half_window,
                             int reach) {
  const int n = static_cast<int>(positions.rows());
  std::vector<int> jumps;
  if (!(radius_m > 0)) return jumps;  // off
  const auto seen = [&](int g) { return positions.row(g).allFinite(); };
  std::vector<int> window;  // the frames with a sample within half_window
  std::vector<double> axis;
  for (int f = 0; f < n; ++f) {
    if (!seen(f)) continue;
    window.clear();
    for (int g = std::max(0, f - half_window); g <= std::min(n - 1, f + half_window); ++g)
      if (seen(g)) window.push_back(g);
    if (window.size() < 3 && reach > half_window) {
      // A sample beside a gap: the nearest half_window samples on each side within `reach`.
      window.assign(1, f);
      for (int g = f - 1, k = 0; g >= std::max(0, f - reach) && k < half_window; --g)
        if (seen(g)) window.push_back(g), ++k;
      for (int g = f + 1, k = 0; g <= std::min(n - 1, f + reach) && k < half_window; ++g)
        if (seen(g)) window.push_back(g), ++k;
    }
    if (window.size() < 3) continue;
    Eigen::Vector3d median;
    for (int a = 0; a < 3; ++a) {
      axis.clear();
      for (const int g : window) axis.push_back(positions(g, a));
      std::sort(axis.begin(), axis.end());
      const std::size_t m = axis.size() / 2;
      median[a] = axis.size() % 2 == 1 ? axis[m] : 0.5 * (axis[m - 1] + axis[m]);
    }
    if ((positions.row(f).transpose() - median).norm() > radius_m) jumps.push_back(f);
  }
  return jumps;
}

std::vector<Track> BuildTracks(const std::vector<std::string>& names,
                               const std::vector<FrameDetections>& detections,
                               const DepthOfFrame& depth_of_frame, const CameraIntrinsics& camera,
                               const std::vector<double>& times, const TrackOptions& options,
                               const ModelDepthOfFrame& model_depth_of_frame,
                               const std::vector<std::vector<double>>& measured_depth,
                               const Image<float>& static_depth) {
  const int n = static_cast<int>(detections.size());
  if (static_cast<int>(times.size()) != n)
    throw Error(fmt::format("tracks: {} frames of detections but {} timestamps", n, times.size()));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Track> tracks(names.size());
  for (std::size_t c = 0; c < names.size(); ++c) {
    tracks[c].name = names[c];
    tracks[c].class_id = static_cast<int>(c);
    tracks[c].pixel = Eigen::MatrixXd::Constant(n, 2, nan);
    tracks[c].depth = Eigen::VectorXd::Constant(n, nan);
    tracks[c].model_depth = Eigen::VectorXd::Constant(n, nan);
  }
  const bool check_background = static_depth.width() > 0;
  std::vector<int> previous_frame(names.size(), -1);  // the last frame with a detection
  // Pass 1: the best detection per class and frame, and its window depth.
  for (int f = 0; f < n; ++f) {
    std::vector<const detect::Detection*> best(names.size(), nullptr);
    for (const auto& d : detections[static_cast<std::size_t>(f)]) {
      if (d.class_id < 0 || d.class_id >= static_cast<int>(names.size())) continue;
      if (d.confidence < options.min_confidence) continue;
      auto& b = best[static_cast<std::size_t>(d.class_id)];
      if (!b || d.confidence > b->confidence) b = &d;
    }
    if (std::none_of(best.begin(), best.end(), [](auto* p) { return p != nullptr; })) continue;
    const Image<float> depth = depth_of_frame(f);
    const auto half_of = [&](const auto& box) {
      return std::clamp(
          static_cast<int>(std::lround(options.window_fraction * std::min(box.width, box.height))),
          options.min_window_px, options.max_window_px);
    };
    bool needs_model = false;
    for (std::size_t c = 0; c < names.size(); ++c) {
      if (!best[c]) continue;
      const auto& box = best[c]->box;
      Track& t = tracks[c];
      t.pixel.row(f) = box.center.transpose();
      ++t.detected_frames;
      const bool measured = c < measured_depth.size() &&
                            static_cast<std::size_t>(f) < measured_depth[c].size() &&
                            std::isfinite(measured_depth[c][static_cast<std::size_t>(f)]);
      const double m = measured ? measured_depth[c][static_cast<std::size_t>(f)] : nan;
      double valid_fraction = 1;
      t.depth[f] = measured ? (m > 0 ? m : nan)
                            : WindowMedianDepth(depth, box.center.x(), box.center.y(), half_of(box),
                                                &valid_fraction);
      if (check_background && !measured && std::isfinite(t.depth[f]) && previous_frame[c] >= 0) {
        const int p = previous_frame[c];
        const double speed = (box.center - t.pixel.row(p).transpose()).norm() / (f - p);
        const double moving =
            std::max(options.background_min_speed_px,
                     options.background_speed_fraction * std::max<double>(box.width, box.height));
        const double behind =
            WindowMedianDepth(static_depth, box.center.x(), box.center.y(), half_of(box));
        const bool background =
            std::isfinite(behind) && t.depth[f] > behind - options.background_margin_m;
        if (speed > moving && (background || valid_fraction < options.moving_min_valid_fraction)) {
          t.depth[f] = nan;
          ++t.background_frames;
        }
      }
      previous_frame[c] = f;
      if (std::isfinite(t.depth[f]))
        ++t.depth_frames;
      else
        needs_model = true;
    }
    if (!needs_model || !model_depth_of_frame) continue;
    const Image<float> model = model_depth_of_frame(f, depth);
    for (std::size_t c = 0; c < names.size(); ++c) {
      Track& t = tracks[c];
      if (!best[c] || std::isfinite(t.depth[f])) continue;
      const auto& box = best[c]->box;
      t.model_depth[f] = WindowMedianDepth(model, box.center.x(), box.center.y(), half_of(box));
      if (std::isfinite(t.model_depth[f])) ++t.model_depth_frames;
    }
  }
  // Pass 2: fill and smooth each track.
  for (Track& t : tracks) {
    if (t.detected_frames == 0)
      throw Error(fmt::format("tracks: '{}' is never detected in the {} frames", t.name, n));
    if (t.depth_frames == 0 && t.model_depth_frames == 0)
      throw Error(
          fmt::format("tracks: '{}' is detected in {} frames but never with valid depth "
                      "(NaN or 0 everywhere in its boxes)",
                      t.name, t.detected_frames));
    t.filled = Eigen::MatrixXd::Constant(n, 3, nan);
    t.fill.assign(static_cast<std::size_t>(n), Fill::kCarriedForward);
    // Depth of detected frames without valid depth: linear in time between valid neighbours.
    std::vector<int> valid;
    for (int f = 0; f < n; ++f)
      if (std::isfinite(t.depth[f])) valid.push_back(f);
    for (int f = 0; f < n; ++f) {
      if (!std::isfinite(t.pixel(f, 0))) continue;
      double z = t.depth[f];
      Fill kind = Fill::kMeasured;
      if (!std::isfinite(z) && std::isfinite(t.model_depth[f])) {
        kind = Fill::kDepthModel;
        z = t.model_depth[f];
      } else if (!std::isfinite(z) && valid.empty()) {
        continue;  // no sensor depth at all: carried from model-depth frames
      } else if (!std::isfinite(z)) {
        kind = Fill::kDepthInterpolated;
        const auto it = std::lower_bound(valid.begin(), valid.end(), f);
        if (it == valid.begin()) {
          z = t.depth[*it];
        } else if (it == valid.end()) {
          z = t.depth[valid.back()];
        } else {
          const int a = *(it - 1), b = *it;
          const double w =
              (times[static_cast<std::size_t>(f)] - times[static_cast<std::size_t>(a)]) /
              (times[static_cast<std::size_t>(b)] - times[static_cast<std::size_t>(a)]);
          z = (1 - w) * t.depth[a] + w * t.depth[b];
        }
      }
      t.filled.row(f) = camera.Unproject(t.pixel(f, 0), t.pixel(f, 1), z).transpose();
      t.fill[static_cast<std::size_t>(f)] = kind;
    }
    const std::vector<int> jumps =
        OneOffJumps(t.filled, options.outlier_radius_m, options.outlier_half_window_frames,
                    options.outlier_reach_frames);
    for (const int f : jumps) t.filled.row(f).setConstant(nan);
    FillGaps(t.filled, t.fill);
    for (const int f : jumps)
      if (t.fill[static_cast<std::size_t>(f)] == Fill::kCarriedForward) {
        t.fill[static_cast<std::size_t>(f)] = Fill::kOutlier;
        ++t.outlier_frames;
      }
    t.smoothed = SmoothConstantVelocity(times, t.filled, options.kalman);
  }
  return tracks;
}

void FillGaps(Eigen::MatrixXd& p, std::vector<Fill>& fill) {
  const int n = static_cast<int>(p.rows());
  if (fill.size() != static_cast<std::size_t>(n))
    fill.assign(static_cast<std::size_t>(n), Fill::kMeasured);
  const auto complete = [&](int f) { return p.row(f).array().isFinite().all(); };
  int first = 0;
  while (first < n && !complete(first)) ++first;
  if (first == n) throw Error(fmt::format("tracks: none of the {} rows has a value", n));
  for (int f = 0; f < first; ++f) {
    p.row(f) = p.row(first);
    fill[static_cast<std::size_t>(f)] = Fill::kBackfilled;
  }
  for (int f = first + 1; f < n; ++f)
    if (!complete(f)) {
      p.row(f) = p.row(f - 1);
      fill[static_cast<std::size_t>(f)] = Fill::kCarriedForward;
    }
}

std::vector<FrameDetections> DropDetections(const std::vector<FrameDetections>& detections,
                                            double fraction, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<FrameDetections> out(detections.size());
  for (std::size_t f = 0; f < detections.size(); ++f)
    for (const auto& d : detections[f])
      if (rng.Uniform() >= fraction) out[f].push_back(d);
  return out;
}

std::string TrackCsv(const Track& t, const std::vector<double>& times) {
  std::string s = "frame,time_s,x,y,z,raw_x,raw_y,raw_z,u,v,depth,fill\n";
  const auto num = [](double v) {
    return std::isfinite(v) ? fmt::format("{}", v) : std::string();  // shortest round trip
  };
  for (int f = 0; f < t.smoothed.rows(); ++f) {
    s += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", f, times[static_cast<std::size_t>(f)],
                     num(t.smoothed(f, 0)), num(t.smoothed(f, 1)), num(t.smoothed(f, 2)),
                     num(t.filled(f, 0)), num(t.filled(f, 1)), num(t.filled(f, 2)),
                     num(t.pixel(f, 0)), num(t.pixel(f, 1)), num(t.depth[f]),
                     FillName(t.fill[static_cast<std::size_t>(f)]));
  }
  return s;
}

CsvTrajectory ReadTrajectoryCsv(const std::filesystem::path& file, const CsvReadOptions& options) {
  std::istringstream in(ReadFile(file));
  std::string line;
  if (!std::getline(in, line)) throw Error(fmt::format("{}: empty file", file.string()));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> header;
  {
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) header.push_back(cell);
  }
  const auto find = [&](const std::string& name) -> std::ptrdiff_t {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : it - header.begin();
  };
  const auto column = [&](const std::string& name) {
    const auto c = find(name);
    if (c < 0)
      throw Error(fmt::format("{}:1: no '{}' column (the header needs time_s, x, y, z)",
                              file.string(), name));
    return static_cast<std::size_t>(c);
  };
  CsvTrajectory out;
  out.raw = options.prefer_raw && find("raw_x") >= 0 && find("raw_y") >= 0 && find("raw_z") >= 0;
  const std::string prefix = out.raw ? "raw_" : "";
  const std::size_t ct = column("time_s");
  const std::array<std::size_t, 3> cxyz = {column(prefix + "x"), column(prefix + "y"),
                                           column(prefix + "z")};
  const std::ptrdiff_t cfill = options.prefer_raw ? find("fill") : -1;
  std::vector<Eigen::Vector3d> rows;
  for (int no = 2; std::getline(in, line); ++no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    const auto cell = [&](std::size_t c) { return c < cells.size() ? cells[c] : std::string(); };
    const auto is_missing = [](const std::string& v) {
      return v.empty() || v == "nan" || v == "NaN" || v == "NAN";
    };
    const auto value = [&](std::size_t c, const std::string& name) {
      const std::string v = cell(c);
      if (v.empty()) throw Error(fmt::format("{}:{}: '{}' is empty", file.string(), no, name));
      try {
        std::size_t used = 0;
        const double d = std::stod(v, &used);
        if (used != v.size() || !std::isfinite(d)) throw std::invalid_argument("");
        return d;
      } catch (const std::exception&) {
        throw Error(fmt::format("{}:{}: '{}' is not a number: '{}'", file.string(), no, name, v));
      }
    };
    out.times.push_back(value(ct, "time_s"));
    const int missing = static_cast<int>(is_missing(cell(cxyz[0]))) +
                        static_cast<int>(is_missing(cell(cxyz[1]))) +
                        static_cast<int>(is_missing(cell(cxyz[2])));
    if (missing == 3 && options.allow_missing) {
      rows.emplace_back(Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
      if (out.missing_rows++ == 0) out.first_missing_line = no;
    } else if (missing > 0 && missing < 3 && options.allow_missing) {
      throw Error(fmt::format(
          "{}:{}: {}x, {}y, {}z: some are missing, some not (a missed frame has all three "
          "empty or nan)",
          file.string(), no, prefix, prefix, prefix));
    } else {
      const double x = value(cxyz[0], prefix + "x");  // in order: the first bad one is named
      const double y = value(cxyz[1], prefix + "y");
      const double z = value(cxyz[2], prefix + "z");
      rows.emplace_back(x, y, z);
    }
    if (cfill >= 0) {
      const std::string f = cell(static_cast<std::size_t>(cfill));
      bool known = false;
      for (const Fill kind : {Fill::kMeasured, Fill::kDepthInterpolated, Fill::kCarriedForward,
                              Fill::kBackfilled, Fill::kDepthModel, Fill::kOutlier})
        if (f == FillName(kind)) {
          out.fill.push_back(kind);
          known = true;
        }
      if (!known)
        throw Error(
            fmt::format("{}:{}: 'fill' is '{}', not one of measured, depth_interpolated, "
                        "carried_forward, backfilled, depth_model, outlier",
                        file.string(), no, f));
    }
  }
  for (std::size_t i = 1; i < out.times.size(); ++i)
    if (!(out.times[i] > out.times[i - 1]))
      throw Error(fmt::format("{}: time_s does not increase at row {} ({} after {})", file.string(),
                              i + 1, out.times[i], out.times[i - 1]));
  out.position.resize(static_cast<long>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i)
    out.position.row(static_cast<long>(i)) = rows[i].transpose();
  return out;
}

std::string TrajectoryCsv(const std::vector<double>& times, const Eigen::MatrixXd& p) {
  // Shortest representations that read back to the same doubles (round-trip precision).
  std::string s = "frame,time_s,x,y,z\n";
  for (int i = 0; i < p.rows(); ++i)
    s += fmt::format("{},{},{},{},{}\n", i, times[static_cast<std::size_t>(i)], p(i, 0), p(i, 1),
                     p(i, 2));
  return s;
}

}  // namespace cad2skill::trajectory
