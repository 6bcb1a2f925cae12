#include "task/plots.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "core/file_names.h"
#include "detect/plots.h"

namespace cad2skill::task {
namespace fs = std::filesystem;
namespace {

const double kNan = std::numeric_limits<double>::quiet_NaN();

std::pair<double, double> Range(const std::vector<detect::Series>& series) {
  double lo = 1e300, hi = -1e300;
  for (const auto& s : series)
    for (double v : s.y)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (lo > hi) return {0, 1};
  const double pad = std::max(0.01, 0.05 * (hi - lo));
  return {lo - pad, hi + pad};
}

cv::Mat Panel(const std::vector<double>& x, const std::vector<detect::Series>& series,
              const std::string& title, const std::string& x_label, const std::string& y_label) {
  const auto [lo, hi] = Range(series);
  return detect::PlotLines(x, series, title, x_label, y_label, lo, hi);
}

}  // namespace

std::vector<fs::path> WriteImitationPlots(const ImitateResult& r, const fs::path& out) {
  std::vector<fs::path> files;
  const fs::path dir = out / "plots";
  fs::create_directories(dir);
  const std::vector<double>& t = r.times;
  const char* axes[3] = {"x", "y", "z"};
  // Trajectories: one panel per camera axis, every track.
  {
    std::vector<cv::Mat> panels;
    for (int a = 0; a < 3; ++a) {
      std::vector<detect::Series> series;
      for (std::size_t k = 0; k < r.tracks.size(); ++k) {
        const auto& tr = r.tracks[k];
        std::vector<double> y(static_cast<std::size_t>(tr.smoothed.rows()));
        for (int f = 0; f < tr.smoothed.rows(); ++f)
          y[static_cast<std::size_t>(f)] = tr.smoothed(f, a);
        series.push_back({tr.name, y,
                          k == 0 ? cv::Scalar(0, 0, 0) : detect::ClassColor(static_cast<int>(k)),
                          k == 0 ? 2 : 1});
      }
      panels.push_back(Panel(t, series,
                             fmt::format("trajectories, camera {} (Kalman + RTS)", axes[a]),
                             "time (s)", fmt::format("{} (m)", axes[a])));
    }
    cv::Mat img;
    cv::vconcat(panels, img);
    files.push_back(dir / "trajectories.png");
    detect::WriteImageFile(files.back(), img);
  }
  // Segmentation: distance from the initial position, coloured by phase; the hand's distance
  // to the same point; grasp and release marked.
  for (const auto& s : r.segmentation.objects) {
    const trajectory::Track* tr = nullptr;
    for (const auto& x : r.tracks)
      if (x.name == s.name) tr = &x;
    if (!tr) continue;
    const std::size_t n = t.size();
    std::vector<double> before(n, kNan), moving(n, kNan), after(n, kNan), hand(n, kNan),
        grasp(n, kNan), release(n, kNan);
    for (std::size_t f = 0; f < n; ++f) {
      const double d = (tr->smoothed.row(static_cast<long>(f)).transpose() - s.initial).norm();
      (s.phase[f] == segmentation::Phase::kBeforePick ? before
       : s.phase[f] == segmentation::Phase::kMoving   ? moving
                                                      : after)[f] = d;
      hand[f] = (r.tracks[0].smoothed.row(static_cast<long>(f)).transpose() - s.initial).norm();
    }
    grasp[static_cast<std::size_t>(s.grasp)] = hand[static_cast<std::size_t>(s.grasp)];
    release[static_cast<std::size_t>(s.release)] =
        (tr->smoothed.row(s.release).transpose() - s.initial).norm();
    std::vector<detect::Series> series = {
        {"before pick", before, {200, 120, 0}, 3, true},
        {"moving", moving, {0, 140, 255}, 3, true},
        {"after place", after, {60, 170, 60}, 3, true},
        {"hand", hand, {90, 90, 90}, 1},
        {fmt::format("grasp (frame {})", s.grasp), grasp, {0, 0, 220}, 9, true},
        {fmt::format("release (frame {})", s.release), release, {220, 0, 160}, 9, true}};
    files.push_back(dir / fmt::format("segmentation_{}.png", FileNameFor(s.name)));
    detect::WriteImageFile(files.back(),
                           Panel(t, series, fmt::format("{}: GMM segmentation", s.name), "time (s)",
                                 "distance from its initial position (m)"));
  }
  // Skills: demonstration, reproduction and adaptation (goal moved 5 cm along x and y).
  for (const auto& a : r.task.actions) {
    for (const auto& [name, d, from, to] :
         {std::tuple{"reach", &a.reach, a.reach_start_frame, a.grasp_frame},
          std::tuple{"move", &a.move, a.grasp_frame, a.release_frame}}) {
      const double dt = 1.0 / std::max(1.0, r.task.fps);
      const Eigen::MatrixXd rep = d->Reproduce(dt);
      const Eigen::VectorXd goal = d->goal() + Eigen::Vector3d(0.05, 0.05, 0.0);
      const Eigen::MatrixXd ada = d->Rollout(d->start(), goal, dt);
      std::vector<double> x;
      for (int i = 0; i < rep.rows(); ++i) x.push_back(i * dt);
      std::vector<cv::Mat> panels;
      for (int k = 0; k < 3; ++k) {
        std::vector<double> demo(x.size(), kNan), repro(x.size()), adapt(x.size());
        for (int f = from; f <= to && f - from < static_cast<int>(x.size()); ++f) {
          const Eigen::Vector3d p =
              r.task.robot_from_camera * Eigen::Vector3d(r.tracks[0].smoothed.row(f).transpose());
          demo[static_cast<std::size_t>(f - from)] = p[k];
        }
        for (std::size_t i = 0; i < x.size(); ++i) {
          repro[i] = rep(static_cast<long>(i), k);
          adapt[i] = ada(static_cast<long>(i), k);
        }
        panels.push_back(Panel(
            x,
            {{"demonstration", demo, {0, 0, 0}, 2},
             {"reproduction", repro, {220, 120, 0}, 2},
             {"adaptation (goal +5 cm x, y)", adapt, {0, 0, 220}, 2}},
            fmt::format("{} {}: DMP, lambda {:g}, {}", name, a.object, d->params().ridge, axes[k]),
            "time (s)", fmt::format("{} (m, robot frame)", axes[k])));
      }
      cv::Mat img;
      cv::vconcat(panels, img);
      files.push_back(dir / fmt::format("dmp_{}_{}.png", FileNameFor(a.object), name));
      detect::WriteImageFile(files.back(), img);
    }
  }
  return files;
}

}  // namespace cad2skill::task
