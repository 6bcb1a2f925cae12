#include "segmentation/segment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace cad2skill::segmentation {
namespace {

// Whether trajectory `t` has a value at frame f (the hand before it is first seen has none).
bool Seen(const Trajectory& t, int f) {
  return t.valid.empty() || t.valid[static_cast<std::size_t>(f)];
}

// A run of still frames, inclusive.
struct Stop {
  int first = 0, last = 0;
};

// Frames where every position of `t` within `half_window` frames lies within `radius` of the
// frame's own (a frame whose window holds an unseen frame is not still), as runs: the hand's
// stops, and a piece's rests.
std::vector<Stop> Stills(const Trajectory& t, double radius, int half_window) {
  const int n = static_cast<int>(t.position.rows());
  std::vector<Stop> stops;
  int run_start = -1;
  for (int f = 0; f <= n; ++f) {
    bool still = f < n && Seen(t, f);
    for (int g = std::max(0, f - half_window); still && g <= std::min(n - 1, f + half_window); ++g)
      still = Seen(t, g) && (t.position.row(g) - t.position.row(f)).norm() <= radius;
    if (still && run_start < 0) run_start = f;
    if (!still && run_start >= 0) {
      stops.push_back({run_start, f - 1});
      run_start = -1;
    }
  }
  return stops;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The grasps, each searched between the previous release (by release order) and its own: the
// hand's nearest approach to the piece's initial position, then the end of its stay there (the
// end of the stop that holds it, or lies within stop_after_frames of it, where `stops` are
// given; else the last frame within grasp_tolerance_m of the nearest distance).
void FindGrasps(const Trajectory& hand, int first_hand, const SegmentOptions& options,
                const std::vector<Stop>& stops, std::vector<ObjectSegmentation>& segs) {
  const int n = static_cast<int>(hand.position.rows());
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
    s.grasp = -1;
    for (int f = std::min(from, s.release - 1); f <= s.release; ++f) {
      if (f < 0 || f >= n || !Seen(hand, f)) continue;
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
    s.grasp_source = "nearest";
    // The stop at the piece: the one holding the nearest approach, else the nearest one within
    // stop_after_frames of it; it must end before the release.
    const Stop* at = nullptr;
    int gap = options.stop_after_frames + 1;
    for (const Stop& stop : stops) {
      const int d = s.grasp < stop.first  ? stop.first - s.grasp
                    : s.grasp > stop.last ? s.grasp - stop.last
                                          : 0;
      if (d < gap && stop.last + 1 < s.release) {
        gap = d;
        at = &stop;
      }
    }
    if (at != nullptr) {
      s.grasp = at->last + 1;
      s.grasp_source = "hand_stop";
    } else if (options.grasp_tolerance_m > 0) {
      // The hand stays at the piece while the fingers close; the pick starts as it leaves.
      while (s.grasp + 1 < s.release && Seen(hand, s.grasp + 1) &&
             (hand.position.row(s.grasp + 1).transpose() - s.initial).norm() <=
                 best + options.grasp_tolerance_m)
        ++s.grasp;
      if (s.grasp != s.grasp_nearest) s.grasp_source = "stay";
    }
    from = s.release;
  }
}

}  // namespace

Segmentation Segment(const Trajectory& hand, const std::vector<Trajectory>& objects,
                     const SegmentOptions& options) {
  const int n = static_cast<int>(hand.position.rows());
  int first_hand = -1;
  for (int f = 0; f < n && first_hand < 0; ++f)
    if (Seen(hand, f)) first_hand = f;
  if (first_hand < 0) throw Error("segment: the hand is never seen");
  if (objects.empty()) throw Error("segment: no object trajectories");
  const std::vector<Stop> stops =
      options.hand_stops ? Stills(hand, options.stop_radius_m, options.stop_half_window_frames)
                         : std::vector<Stop>{};
  std::vector<ObjectSegmentation> segs;
  std::vector<int> last_before_of;  // per object: its last pre-pick frame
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
    // A pre-pick frame is in the first frame's component and near the initial position (a broad
    // component can also hold a blip long after the place: the hand hiding the placed piece).
    s.initial = o.position.topRows(options.initial_frames).colwise().mean().transpose();
    // The piece's track at frame f to point p.
    const auto gap = [&o](int f, const Eigen::Vector3d& p) {
      return (o.position.row(f).transpose() - p).norm();
    };
    int last_before = n - 1;
    while (last_before > 0 && (s.component[static_cast<std::size_t>(last_before)] != c_first ||
                               gap(last_before, s.initial) > options.pick_radius_m))
      --last_before;
    s.release = last_before + 1;
    s.departure = last_before + 1;
    while (s.component[static_cast<std::size_t>(s.release)] != c_last) ++s.release;
    s.final = o.position.bottomRows(options.initial_frames).colwise().mean().transpose();
    s.release_mixture = s.release;
    const std::vector<Stop> rests =
        Stills(o, options.stop_radius_m, options.stop_half_window_frames);
    if (options.place_from_first_rest)
      for (const Stop& rest : rests) {
        if (rest.first <= last_before ||
            s.component[static_cast<std::size_t>(rest.first)] != c_last)
          continue;
        // Only the rest's frames with the hand clear of the piece: a hand that hides the placed
        // piece holds its box still at the hand's.
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int clear = 0;
        for (int f = rest.first; f <= rest.last; ++f) {
          if (Seen(hand, f) &&
              (hand.position.row(f) - o.position.row(f)).norm() <= options.place_clear_m)
            continue;
          sum += o.position.row(f).transpose();
          ++clear;
        }
        if (clear < options.initial_frames) continue;
        s.final = sum / clear;
        break;
      }
    // The piece's own departure: the end of its last rest near the initial position before the
    // mixture's release (see SegmentOptions).
    for (const Stop& rest : rests) {
      if (rest.last >= s.release_mixture) break;
      if (gap(rest.last, s.initial) <= options.rest_radius_m) {
        s.departure = rest.last + 1;
        s.departure_source = "rest";
      }
    }
    // A departure the piece's track takes back: after it the track leaves the rest radius and
    // returns within pick_radius_m of the initial position (the last pre-pick frame) before the
    // release. A piece does not come back to its rest once carried; a box does that when the hand
    // covering the piece makes it jump. The mixture's frame stands.
    if (s.departure_source == "rest") {
      bool left = false;
      for (int f = s.departure; f < last_before && !left; ++f)
        left = gap(f, s.initial) > options.rest_radius_m;
      if (left) {
        s.departure = last_before + 1;
        s.departure_source = "mixture";
      }
    }
    // The hand's arrival at the place (see SegmentOptions).
    const int lo = std::max(last_before, s.release - options.hand_search_frames);
    const int hi = std::min(n - 1, s.release + options.hand_search_frames);
    std::vector<double> d(static_cast<std::size_t>(hi - lo + 1),
                          std::numeric_limits<double>::infinity());
    for (int f = lo; f <= hi; ++f)
      if (Seen(hand, f))
        d[static_cast<std::size_t>(f - lo)] = (hand.position.row(f).transpose() - s.final).norm();
    const double nearest = *std::min_element(d.begin(), d.end());
    if (std::isfinite(nearest)) {
      int arrival = lo;
      while (!(d[static_cast<std::size_t>(arrival - lo)] <= nearest + options.hand_tolerance_m))
        ++arrival;
      // A piece is released at its place: where its track is farther from it than a hidden
      // piece's box can shift (rest_radius_m), the hand only passes by (or its track jumped).
      const bool at_place = gap(arrival, s.final) <= options.rest_radius_m;
      if (std::abs(s.release - arrival) > options.hand_lag_frames && at_place) {
        s.release = arrival;
        s.release_from_hand = true;
        s.release_source = "hand_arrival";
      }
    }
    // The piece settles: the first frame after the pick from which it stays at its place.
    const int stay = options.initial_frames;
    for (int f = last_before + 1, run = 0; f < n && s.settle < 0; ++f) {
      run = gap(f, s.final) <= options.settle_tolerance_m ? run + 1 : 0;
      if (run == stay) s.settle = f - stay + 1;
    }
    segs.push_back(std::move(s));
    last_before_of.push_back(last_before);
  }
  FindGrasps(hand, first_hand, options, {}, segs);
  if (!stops.empty()) {
    // The release: the stop at the place (see SegmentOptions), with the grasp distances found
    // from the releases above; then the grasps again between the new releases. The grasp
    // distances depend on the releases before them (a release found late narrows the next
    // piece's grasp search), so this repeats, from the same releases, with the new grasps'
    // distances until no release changes (at most `release_rounds` times).
    // Per piece, the stops that can be its release (the search window and the departure do not
    // change between rounds) and the release found before the stops.
    struct Release {
      int frame;
      bool from_hand;
      std::string source;
      std::vector<const Stop*> candidates;
    };
    std::vector<Release> before;
    for (std::size_t i = 0; i < segs.size(); ++i) {
      const ObjectSegmentation& s = segs[i];
      // Up to the piece's settling; one piece at a time: before the next one leaves its rest.
      int placed_by = s.settle >= 0 ? s.settle : n - 1;
      for (const ObjectSegmentation& other : segs)
        if (other.departure > s.departure) placed_by = std::min(placed_by, other.departure);
      const int lo = std::max(last_before_of[i] - options.stop_before_frames, first_hand);
      const int hi = placed_by + options.stop_after_frames;
      Release r{s.release, s.release_from_hand, s.release_source, {}};
      for (const Stop& stop : stops) {
        if (stop.first <= lo || stop.first > hi) continue;
        // Not before the piece left its rest: the hand stopped there is the grasp's stop.
        if (options.place_from_first_rest && s.departure_source == "rest" &&
            stop.first < s.departure)
          continue;
        r.candidates.push_back(&stop);
      }
      before.push_back(std::move(r));
    }
    for (int round = 0; round < options.release_rounds; ++round) {
      std::vector<int> previous;
      for (std::size_t i = 0; i < segs.size(); ++i) {
        ObjectSegmentation& s = segs[i];
        previous.push_back(s.release);
        s.release = before[i].frame;
        s.release_from_hand = before[i].from_hand;
        s.release_source = before[i].source;
        double best = std::numeric_limits<double>::infinity();
        const Stop* at = nullptr;
        for (const Stop* stop : before[i].candidates) {
          std::vector<double> mismatch;
          for (int f = stop->first; f <= stop->last; ++f)
            mismatch.push_back(
                std::abs((hand.position.row(f).transpose() - s.final).norm() - s.grasp_distance_m));
          const double m = Median(std::move(mismatch));
          if (m < best) {
            best = m;
            at = stop;
          }
        }
        if (at != nullptr && best <= options.stop_match_m) {
          s.release = at->first;
          s.release_from_hand = true;
          s.release_source = "hand_stop";
        }
      }
      FindGrasps(hand, first_hand, options, stops, segs);
      bool changed = false;
      for (std::size_t i = 0; i < segs.size(); ++i) changed |= segs[i].release != previous[i];
      if (!changed && round > 0) break;
    }
  }
  // The grasp against the piece's own departure (see SegmentOptions).
  for (ObjectSegmentation& s : segs) {
    if (options.grasp_agree_frames > 0 && s.departure_source == "rest" &&
        std::abs(s.grasp - s.departure) > options.grasp_agree_frames && s.departure < s.release &&
        s.departure > first_hand) {
      s.grasp = s.departure;
      s.grasp_source = "departure";
    }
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
  o.stop_half_window_frames = scale(o.stop_half_window_frames);
  o.stop_before_frames = scale(o.stop_before_frames);
  o.stop_after_frames = scale(o.stop_after_frames);
  if (o.grasp_agree_frames > 0) o.grasp_agree_frames = scale(o.grasp_agree_frames);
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
                              {"grasp_source", s.grasp_source},
                              {"release_frame", s.release},
                              {"release_mixture_frame", s.release_mixture},
                              {"release_from_hand", s.release_from_hand},
                              {"release_source", s.release_source},
                              {"settle_frame", s.settle},
                              {"departure_frame", s.departure},
                              {"departure_source", s.departure_source},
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
