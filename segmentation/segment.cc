#include "segmentation/segment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace cad2skill::segmentation {

Segmentation Segment(const Trajectory& hand, const std::vector<Trajectory>& objects,
                     const SegmentOptions& options) {
  const int n = static_cast<int>(hand.position.rows());
  const auto hand_ok = [&](int f) {
    return hand.valid.empty() || hand.valid[static_cast<std::size_t>(f)];
  };
  int first_hand = -1;
  for (int f = 0; f < n && first_hand < 0; ++f)
    if (hand_ok(f)) first_hand = f;
  if (first_hand < 0) throw Error("segment: the hand is never seen");
  if (objects.empty()) throw Error("segment: no object trajectories");
  std::vector<ObjectSegmentation> segs;
  for (const auto& o : objects) {
    if (o.position.rows() != n)
      throw Error(fmt::format("segment: object '{}' has {} frames, the hand {}", o.name,
                              o.position.rows(), n));
    if (n < std::max(options.components, 2 * options.initial_frames))
      throw Error(fmt::format("segment: object '{}': {} frames are too few for {} components",
                              o.name, n, options.components));
    if (!o.position.allFinite())
      throw Error(fmt::format("segment: object '{}' has NaN or infinite positions", o.name));
    ObjectSegmentation s;
    s.name = o.name;
    const Gmm g = Gmm::Fit(o.position, options.components, options.gmm);
    s.component = g.Predict(o.position);
    const int c_first = s.component.front(), c_last = s.component.back();
    if (c_first == c_last)
      throw Error(
          fmt::format("segment: object '{}' does not move (its first and last frames are "
                      "in the same mixture component; was it detected?)",
                      o.name));
    s.phase.resize(static_cast<std::size_t>(n));
    for (int f = 0; f < n; ++f) {
      const int c = s.component[static_cast<std::size_t>(f)];
      s.phase[static_cast<std::size_t>(f)] = c == c_first  ? Phase::kBeforePick
                                             : c == c_last ? Phase::kAfterPlace
                                                           : Phase::kMoving;
    }
    // The first post-place frame after the last pre-pick one: occlusions that briefly move a
    // resting object's box into another component later on do not delay the release.
    int last_before = n - 1;
    while (s.component[static_cast<std::size_t>(last_before)] != c_first) --last_before;
    s.release = last_before + 1;
    while (s.component[static_cast<std::size_t>(s.release)] != c_last) ++s.release;
    s.initial = o.position.topRows(options.initial_frames).colwise().mean().transpose();
    s.final = o.position.bottomRows(options.initial_frames).colwise().mean().transpose();
    s.release_mixture = s.release;
    // The hand's arrival at the place (see SegmentOptions).
    const int lo = std::max(last_before, s.release - options.hand_search_frames);
    const int hi = std::min(n - 1, s.release + options.hand_search_frames);
    std::vector<double> d(static_cast<std::size_t>(hi - lo + 1),
                          std::numeric_limits<double>::infinity());
    for (int f = lo; f <= hi; ++f)
      if (hand_ok(f))
        d[static_cast<std::size_t>(f - lo)] = (hand.position.row(f).transpose() - s.final).norm();
    const double nearest = *std::min_element(d.begin(), d.end());
    if (std::isfinite(nearest)) {
      int arrival = lo;
      while (!(d[static_cast<std::size_t>(arrival - lo)] <= nearest + options.hand_tolerance_m))
        ++arrival;
      if (std::abs(s.release - arrival) > options.hand_lag_frames) {
        s.release = arrival;
        s.release_from_hand = true;
      }
    }
    segs.push_back(std::move(s));
  }
  // Grasps, searched between consecutive releases.
  std::vector<int> by_release(segs.size());
  std::iota(by_release.begin(), by_release.end(), 0);
  std::stable_sort(by_release.begin(), by_release.end(), [&](int a, int b) {
    return segs[static_cast<std::size_t>(a)].release < segs[static_cast<std::size_t>(b)].release;
  });
  int from = first_hand;
  for (int idx : by_release) {
    ObjectSegmentation& s = segs[static_cast<std::size_t>(idx)];
    if (s.release <= first_hand)
      throw Error(
          fmt::format("segment: object '{}' is released (frame {}) before the hand is "
                      "first seen (frame {})",
                      s.name, s.release, first_hand));
    double best = std::numeric_limits<double>::infinity();
    for (int f = std::min(from, s.release - 1); f <= s.release; ++f) {
      if (f < 0 || f >= n || !hand_ok(f)) continue;
      const double d = (hand.position.row(f).transpose() - s.initial).norm();
      if (d < best) {
        best = d;
        s.grasp = f;
      }
    }
    if (s.grasp < 0)
      throw Error(fmt::format("segment: no hand frame between {} and the release of '{}' ({})",
                              from, s.name, s.release));
    s.grasp_distance_m = best;
    s.grasp_nearest = s.grasp;
    // The hand stays at the piece while the fingers close; the pick starts as it leaves.
    if (options.grasp_tolerance_m > 0)
      while (s.grasp + 1 < s.release && hand_ok(s.grasp + 1) &&
             (hand.position.row(s.grasp + 1).transpose() - s.initial).norm() <=
                 best + options.grasp_tolerance_m)
        ++s.grasp;
    from = s.release;
  }
  std::stable_sort(segs.begin(), segs.end(),
                   [](const auto& a, const auto& b) { return a.grasp < b.grasp; });
  Segmentation out;
  int start = first_hand;
  for (const auto& s : segs) {
    out.sequence.push_back({"reach", s.name, start, s.grasp});
    out.sequence.push_back({"grasp", s.name, s.grasp, s.grasp});
    out.sequence.push_back({"move", s.name, s.grasp, s.release});
    out.sequence.push_back({"release", s.name, s.release, s.release});
    start = s.release;
  }
  out.objects = std::move(segs);
  return out;
}

SegmentOptions AtFrameRate(SegmentOptions o, double fps) {
  if (!(fps > 0)) return o;
  const auto scale = [&](int frames) {
    return std::max(1, static_cast<int>(std::lround(frames * fps / 30.0)));
  };
  o.hand_search_frames = scale(o.hand_search_frames);
  o.hand_lag_frames = scale(o.hand_lag_frames);
  return o;
}

std::string SegmentationJson(const Segmentation& segmentation,
                             const std::vector<std::string>& static_objects) {
  nlohmann::ordered_json seg;
  seg["order"] = nlohmann::ordered_json::array();
  seg["objects"] = nlohmann::ordered_json::object();
  for (const auto& s : segmentation.objects) {
    seg["order"].push_back(s.name);
    seg["objects"][s.name] = {{"grasp_frame", s.grasp},
                              {"grasp_nearest_frame", s.grasp_nearest},
                              {"release_frame", s.release},
                              {"release_mixture_frame", s.release_mixture},
                              {"release_from_hand", s.release_from_hand},
                              {"grasp_distance_m", s.grasp_distance_m},
                              {"component", s.component}};
  }
  seg["static_objects"] = static_objects;
  seg["sequence"] = nlohmann::ordered_json::array();
  for (const auto& st : segmentation.sequence)
    seg["sequence"].push_back(
        {{"skill", st.skill}, {"object", st.object}, {"start", st.start}, {"end", st.end}});
  return seg.dump(2) + "\n";
}

}  // namespace cad2skill::segmentation
