#include "trajectory/gating.h"

#include <algorithm>
#include <cmath>

namespace cad2skill::trajectory {

std::vector<FrameDetections> GateDetections(const std::vector<FrameDetections>& detections,
                                            int classes, int image_width, const GateOptions& o,
                                            GateStats* stats) {
  const int n = static_cast<int>(detections.size());
  std::vector<FrameDetections> out(detections.size());
  GateStats s;
  s.tracked.assign(static_cast<std::size_t>(classes), 0);
  s.confident = s.rejected = s.restarts = s.tracked;
  for (int c = 0; c < classes; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    bool live = false;
    int last = -1;
    Eigen::Vector2d centre = Eigen::Vector2d::Zero(), velocity = Eigen::Vector2d::Zero();
    double size = 0;
    for (int f = 0; f < n; ++f) {
      std::vector<const detect::Detection*> mine;
      bool confident = false;
      for (const auto& d : detections[static_cast<std::size_t>(f)])
        if (d.class_id == c && d.confidence >= o.floor_confidence) {
          mine.push_back(&d);
          confident = confident || d.confidence >= o.start_confidence;
        }
      s.confident[cu] += confident;
      if (mine.empty()) continue;
      const detect::Detection* pick = nullptr;
      const int gap = live ? f - last : 0;
      if (live) {
        const Eigen::Vector2d predicted =
            centre + velocity * std::min(gap, o.max_extrapolation_frames);
        const double radius =
            std::max(o.gate_min_px_fraction * image_width, o.gate_box_sizes * size) +
            o.gate_growth * image_width * (gap - 1);
        double nearest = radius;
        for (const auto* d : mine) {
          const double dist = (d->box.center - predicted).norm();
          if (dist <= nearest) {
            nearest = dist;
            pick = d;
          }
        }
        if (!pick) ++s.rejected[cu];
      }
      if (!pick && (!live || gap > o.max_gap_frames)) {
        for (const auto* d : mine)
          if (d->confidence >= o.start_confidence && (!pick || d->confidence > pick->confidence))
            pick = d;
        if (pick && live) ++s.restarts[cu];
        if (pick) {
          live = true;
          velocity.setZero();
          last = f;
          centre = pick->box.center;
          size = std::hypot(pick->box.width, pick->box.height);
          ++s.tracked[cu];
          out[static_cast<std::size_t>(f)].push_back(*pick);
          continue;
        }
      }
      if (!pick) continue;
      const Eigen::Vector2d v = (pick->box.center - centre) / std::max(1, f - last);
      velocity = o.velocity_smoothing * v + (1 - o.velocity_smoothing) * velocity;
      centre = pick->box.center;
      size = std::hypot(pick->box.width, pick->box.height);
      last = f;
      ++s.tracked[cu];
      out[static_cast<std::size_t>(f)].push_back(*pick);
    }
  }
  if (stats) *stats = s;
  return out;
}

}  // namespace cad2skill::trajectory
