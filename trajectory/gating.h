// One track per class through weak and missed detections. "The most confident detection per
// class and frame" loses a piece the detector sees weakly and jumps to a distractor of the same
// class; instead each class keeps a track in the image: its box centre is predicted from its
// motion (constant velocity over at most `max_extrapolation_frames`), a detection is accepted
// down to `floor_confidence` inside the gate around the prediction (a radius of `gate_box_sizes`
// times the box's diagonal, at least `gate_min_px_fraction` of the width, growing by
// `gate_growth` of the width per unmatched frame, to at most `gate_max_px_fraction`, for a track
// in motion; a resting one keeps its gate), the
// nearest such one wins when there are two (the nearest confident one, when there is one:
// `prefer_confident`), and a track that has missed more than
// `max_gap_frames` is restarted by a detection of at least `start_confidence` anywhere that the
// next frames confirm (`confirm_frames` of `confirm_window` with a detection near it). Each class's
// track starts at its first confident detection and runs forwards in time, and backwards from
// there, so weak detections before the first confident one count too. The result keeps at most one
// detection per class and frame.
//
// With the hand's box per frame, a lost track follows what only the hand can do: a piece hidden
// for a while has either stayed where it was or was carried. The track remembers the last frame
// the hand came within `hand_reach_fraction` of the width of it; once lost, it is re-found only
// near where the hand has been since then (within the same reach of the hand's boxes), at once;
// a detection of its class elsewhere is a false one (another object, or the piece's twin) and
// does not restart the track, however long the gap.
#pragma once

#include <optional>
#include <vector>

#include "core/oriented_box.h"

#include "trajectory/tracks.h"

namespace cad2skill::trajectory {

struct GateOptions {
  float start_confidence = 0.25f;  // starts (and restarts) a track
  float floor_confidence = 0.05f;  // accepted inside the gate
  double gate_box_sizes = 1.0;
  double gate_min_px_fraction = 0.02;  // of the image width
  double gate_growth = 0.01;           // of the image width per frame since the last match
  double gate_max_px_fraction = 0.15;  // the gate grows to at most this share of the width
  // A track slower than this (pixels per frame) is at rest: its gate does not grow while it is
  // hidden (a resting piece does not move unless the hand carries it).
  double static_px_per_frame = 0.5;
  int max_extrapolation_frames = 5;
  int max_gap_frames = 30;
  // A restart needs detections near it in confirm_frames of the next confirm_window frames.
  int confirm_frames = 3;
  std::size_t confirm_window = 5;
  double velocity_smoothing = 0.5;  // weight of the newest velocity
  // With the hand's boxes: how near (of the image width, beyond the box) the hand must come to a
  // piece to move it, and how many missed frames make a track "lost" for the hand rule.
  bool hand_rule = true;  // off: lost tracks restart anywhere after max_gap_frames
  double hand_reach_fraction = 0.04;
  int hand_gap_frames = 3;
  // With the hand: a confident, confirmed detection on the hand's path outside the gate wins over
  // a weak one (below start_confidence) inside it, as a restart.
  bool confident_overrides_weak = true;
  // In the gate, a detection of at least start_confidence wins over weaker ones nearer the
  // prediction (the nearest such one); only without one does the nearest weak one count. Else a
  // track can slide off its piece onto weak detections beside it (a jittering confident box, a
  // weak one steady a few pixels off) and follow them away when they move with the hand.
  bool prefer_confident = true;
};

struct GateStats {
  std::vector<int> tracked;        // per class: frames with an accepted detection
  std::vector<int> confident;      // per class: frames with a detection >= start_confidence
  std::vector<int> rejected;       // per class: frames whose detections all fell outside the gate
  std::vector<int> restarts;       // per class: restarts after a long gap (or near the hand)
  std::vector<int> hand_rejected;  // per class: confident detections refused by the hand rule
};

// `hand`, when given, has one entry per frame: the hand's box in the image, or none where the
// hand is not seen; `hand_class` (the hand's own class) is gated without it.
std::vector<FrameDetections> GateDetections(
    const std::vector<FrameDetections>& detections, int classes, int image_width,
    const GateOptions& options, GateStats* stats = nullptr,
    const std::vector<std::optional<OrientedBox>>* hand = nullptr, int hand_class = 0);

}  // namespace cad2skill::trajectory
