#include "trajectory/gating.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <limits>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

namespace cad2skill::trajectory {
namespace {

struct Counts {
  int tracked = 0, rejected = 0, restarts = 0, hand_rejected = 0;
};

using HandBoxes = std::vector<std::optional<OrientedBox>>;

// Distance from p to the box (0 inside it).
double DistanceToBox(const Eigen::Vector2d& p, const OrientedBox& b) {
  const Eigen::Vector2d u(std::cos(b.angle_rad), std::sin(b.angle_rad)), v(-u.y(), u.x());
  const Eigen::Vector2d d = p - b.center;
  const double x = std::max(std::abs(d.dot(u)) - b.width / 2, 0.0);
  const double y = std::max(std::abs(d.dot(v)) - b.height / 2, 0.0);
  return std::hypot(x, y);
}

// Whether detections of class c near `d` follow in at least confirm_frames of the next
// confirm_window frames of `order` after position i.
bool Confirmed(const std::vector<FrameDetections>& detections, int c, const detect::Detection& d,
               const std::vector<int>& order, std::size_t i, int image_width,
               const GateOptions& o) {
  const double radius = std::max(o.gate_min_px_fraction * image_width,
                                 o.gate_box_sizes * std::hypot(d.box.width, d.box.height));
  int support = 0;
  for (std::size_t j = i + 1; j < order.size() && j <= i + o.confirm_window; ++j)
    for (const auto& e : detections[static_cast<std::size_t>(order[j])])
      if (e.class_id == c && e.confidence >= o.floor_confidence &&
          (e.box.center - d.box.center).norm() <= radius) {
        ++support;
        break;
      }
  return support >= o.confirm_frames;
}

// One class over the frames in `order` (forward or backward in time), the track started at
// `order[0]` by `seed`. Accepted detections go into `out`.
Counts GateClass(const std::vector<FrameDetections>& detections, int c, int image_width,
                 const GateOptions& o, const std::vector<int>& order, const detect::Detection& seed,
                 const HandBoxes* hand, std::vector<FrameDetections>& out) {
  Counts k;
  const double reach = o.hand_reach_fraction * image_width;
  int touched = -1;  // the last frame the hand was within reach of the track's position
  int last = order[0];
  Eigen::Vector2d centre = seed.box.center, velocity = Eigen::Vector2d::Zero();
  double size = std::hypot(seed.box.width, seed.box.height);
  const auto near_hand = [&](int g, const Eigen::Vector2d& p) {
    const auto& h = (*hand)[static_cast<std::size_t>(g)];
    return h && DistanceToBox(p, *h) <= reach;
  };
  // Where the track was when the hand last came to it (the start of the hand's current stay
  // within reach): the piece rests there until the hand carries it.
  Eigen::Vector2d came_to = centre;
  if (hand && near_hand(order[0], centre)) touched = order[0];
  for (std::size_t i = 1; i < order.size(); ++i) {
    const int f = order[i];
    if (hand && near_hand(f, centre)) {
      if (touched != order[i - 1]) came_to = centre;
      touched = f;
    }
    std::vector<const detect::Detection*> mine;
    for (const auto& d : detections[static_cast<std::size_t>(f)])
      if (d.class_id == c && d.confidence >= o.floor_confidence) mine.push_back(&d);
    if (mine.empty()) continue;
    const int gap = std::abs(f - last);
    const Eigen::Vector2d predicted = centre + velocity * std::min(gap, o.max_extrapolation_frames);
    const double radius = std::min(
        o.gate_max_px_fraction * image_width,
        std::max(o.gate_min_px_fraction * image_width, o.gate_box_sizes * size) +
            (velocity.norm() > o.static_px_per_frame ? o.gate_growth * image_width * (gap - 1)
                                                     : 0.0));
    // The nearest detection in the gate of at least `min_confidence`.
    const auto nearest_in_gate = [&](float min_confidence) {
      const detect::Detection* best = nullptr;
      double nearest = radius;
      for (const auto* d : mine) {
        if (d->confidence < min_confidence) continue;
        const double dist = (d->box.center - predicted).norm();
        if (dist <= nearest) {
          nearest = dist;
          best = d;
        }
      }
      return best;
    };
    const detect::Detection* pick =
        o.prefer_confident ? nearest_in_gate(o.start_confidence) : nullptr;
    if (!pick) pick = nearest_in_gate(0.f);
    const auto on_hand_path = [&](const detect::Detection& d) {
      if (touched < 0) return false;
      for (std::size_t j = i + 1; j-- > 0;) {
        if (near_hand(order[j], d.box.center)) return true;
        if (order[j] == touched) break;
      }
      return false;
    };
    // With the hand: a weak detection in the gate does not hold the track against a confident,
    // confirmed one outside it on the hand's path (a track that slid onto weak detections of
    // another piece near the hand, while its own piece, hidden by the hand, still rests, or stays
    // on a still weak box while its piece is placed elsewhere). A track that moves on weak
    // detections (a carried piece, seen weakly under the fingers) gives way only to one where it
    // was when the hand came to it, not to a confident false one that the hand passes.
    bool restart = false;
    if (hand && o.confident_overrides_weak && pick && pick->confidence < o.start_confidence) {
      for (const auto* d : mine)
        if (d->confidence >= o.start_confidence && (!restart || d->confidence > pick->confidence) &&
            (velocity.norm() <= o.static_px_per_frame ||
             (d->box.center - came_to).norm() <= radius) &&
            on_hand_path(*d) && Confirmed(detections, c, *d, order, i, image_width, o)) {
          pick = d;
          restart = true;
        }
    }
    if (!pick) {
      ++k.rejected;
      // A restart, confirmed by the detections of the next frames (a one-frame false positive
      // does not restart it). Without the hand: after max_gap_frames, anywhere. With it: after
      // hand_gap_frames, only where the hand has been since it last came to the piece (only the
      // hand moves pieces: a carried piece is there).
      if (hand ? gap < o.hand_gap_frames : gap <= o.max_gap_frames) continue;
      for (const auto* d : mine) {
        if (d->confidence < o.start_confidence) continue;
        if (hand && !on_hand_path(*d)) {
          ++k.hand_rejected;
          log::Debug(
              "gating: class {} frame {}: detection at ({:.0f}, {:.0f}) refused: not where the "
              "hand has been since it {} the piece at ({:.0f}, {:.0f}, frame {})",
              c, f, d->box.center.x(), d->box.center.y(),
              touched >= 0 ? fmt::format("came to (frame {})", touched) : "never came to",
              centre.x(), centre.y(), last);
          continue;
        }
        if ((!pick || d->confidence > pick->confidence) &&
            Confirmed(detections, c, *d, order, i, image_width, o))
          pick = d;
      }
      if (!pick) continue;
      restart = true;
    }
    if (restart) {
      ++k.restarts;
      velocity.setZero();
    } else {
      const Eigen::Vector2d v = (pick->box.center - centre) / gap;
      velocity = o.velocity_smoothing * v + (1 - o.velocity_smoothing) * velocity;
    }
    centre = pick->box.center;
    size = std::hypot(pick->box.width, pick->box.height);
    last = f;
    ++k.tracked;
    out[static_cast<std::size_t>(f)].push_back(*pick);
  }
  return k;
}

}  // namespace

std::vector<FrameDetections> GateDetections(const std::vector<FrameDetections>& detections,
                                            int classes, int image_width, const GateOptions& o,
                                            GateStats* stats, const HandBoxes* hand,
                                            int hand_class) {
  if (hand && hand->size() != detections.size())
    throw Error("gating: " + std::to_string(hand->size()) + " hand boxes for " +
                std::to_string(detections.size()) + " frames");
  const int n = static_cast<int>(detections.size());
  std::vector<FrameDetections> out(detections.size());
  GateStats s;
  s.tracked.assign(static_cast<std::size_t>(classes), 0);
  s.confident = s.rejected = s.restarts = s.hand_rejected = s.tracked;
  for (int c = 0; c < classes; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    // The track starts at the class's first confident detection (the most confident in that
    // frame) and runs forwards, and backwards from there over the frames before it.
    const detect::Detection* seed = nullptr;
    int seed_frame = -1;
    for (int f = 0; f < n; ++f) {
      bool confident = false;
      for (const auto& d : detections[static_cast<std::size_t>(f)]) {
        if (d.class_id != c || d.confidence < o.start_confidence) continue;
        confident = true;
        if (seed_frame < 0 || (seed_frame == f && d.confidence > seed->confidence)) {
          seed = &d;
          seed_frame = f;
        }
      }
      s.confident[cu] += confident;
    }
    if (!seed) continue;
    log::Debug("gating: class {}{} starts at frame {} at ({:.0f}, {:.0f}), confidence {:.2f}", c,
               hand ? " (with the hand)" : "", seed_frame, seed->box.center.x(),
               seed->box.center.y(), seed->confidence);
    out[static_cast<std::size_t>(seed_frame)].push_back(*seed);
    ++s.tracked[cu];
    std::vector<int> forward, backward;
    for (int f = seed_frame; f < n; ++f) forward.push_back(f);
    for (int f = seed_frame; f >= 0; --f) backward.push_back(f);
    for (const auto* order : {&forward, &backward}) {
      const Counts k = GateClass(detections, c, image_width, o, *order, *seed,
                                 c == hand_class || !o.hand_rule ? nullptr : hand, out);
      s.tracked[cu] += k.tracked;
      s.hand_rejected[cu] += k.hand_rejected;
      s.rejected[cu] += k.rejected;
      s.restarts[cu] += k.restarts;
    }
  }
  if (stats) *stats = s;
  return out;
}

}  // namespace cad2skill::trajectory
