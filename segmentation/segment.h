// From smoothed 3D trajectories to the task's structure (section 2.4 of the paper): each
// object's trajectory split by a 3-component Gaussian mixture over positions (static before the
// pick, moving, static after the place); the release index is the first frame of the
// post-place component (the one holding the last frame) after the last frame of the pre-pick
// component (the one holding the first frame); the grasp index is where the hand comes nearest the
// object's initial position, searched from the previous object's release (or the first frame with a
// hand) up to this release. Objects are ordered by grasp: Reach(O1), Grasp(O1), Move(O1),
// Release(O1), Reach(O2), ...
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmentation/gmm.h"

namespace cad2skill::segmentation {

struct Trajectory {
  std::string name;
  Eigen::MatrixXd position;  // frames x 3, metres (gaps already filled)
  std::vector<bool> valid;   // frames: false where there is no value (the hand before it is
                             // first seen); empty: all valid
};

struct SegmentOptions {
  int components = 3;
  // Covariance floor 1e-5 m^2 ((3.2 mm)^2) rather than the mixture's 1e-6: with 1e-6 a resting
  // object whose box the hand partly covers (a 5-6 mm shift) becomes a component of its own and
  // the release comes 20 frames late (docs/imitation.md).
  GmmOptions gmm = [] {
    GmmOptions g;
    g.covariance_floor = 1e-5;
    return g;
  }();
  int initial_frames = 10;  // frames averaged for an object's initial and final positions
  // The last pre-pick frame is the last one in the first frame's component within this distance
  // of the initial position.
  double pick_radius_m = 0.03;
  // Occluded placing: when the hand stays over a placed piece (a piece held at its top, or the
  // hand between it and the camera as it withdraws), the piece's box and depth are the hand's
  // until it has gone, and the mixture's release comes late, or the mixture takes the end of the
  // move for the place and it comes early. The hand's arrival at the place is the first frame,
  // within `hand_search_frames` of the mixture's release (either side, not before the last
  // pre-pick frame), where the hand is within `hand_tolerance_m` of its nearest approach to the
  // final position; when it is more than `hand_lag_frames` from the mixture's release and the
  // piece's track there is within `rest_radius_m` of its final position (a piece is released at
  // its place), the release is the arrival (and flagged). Frames at 30 FPS; imitate scales them
  // to the rate.
  // The grasp: the hand's nearest approach to the piece's initial position starts its stay
  // there; the grasp is the last frame of the stay, the hand within `grasp_tolerance_m` of that
  // nearest distance (0: the nearest frame itself, the paper's rule).
  double grasp_tolerance_m = 0.005;
  int hand_search_frames = 60;
  int hand_lag_frames = 10;
  double hand_tolerance_m = 0.003;
  // The hand's stops (zero-velocity segmentation): a person pauses to close the fingers on a
  // piece and again to open them at its place. A frame is still when every hand position within
  // `stop_half_window_frames` of it lies within `stop_radius_m` of it; a stop is a run of still
  // frames. Measured on the simulated demonstrations (docs/imitation.md) they mark grasp and
  // release within a few frames where the mixture and the hand's nearest approach are 30-50
  // frames off (a lifted piece hovering over its place from the side and high views, a hand that
  // hides the placed piece).
  // The release is the start of the stop at the place: among the stops that start from
  // `stop_before_frames` before the last pre-pick frame up to `stop_after_frames` after the
  // piece settles (stays `initial_frames` within `settle_tolerance_m` of its final position; at
  // most the next piece's departure: one piece at a time), the one where the hand is as far
  // from the piece's final position as it was from its initial one at the grasp (a rigid grasp:
  // the hovering before the descent and the pause after the lift are farther), if that
  // difference's median over the stop is within `stop_match_m`; else the rules above stand.
  // The grasp is the end of the stop that holds (or lies within `stop_after_frames` of) the
  // hand's nearest approach to the piece.
  bool hand_stops = true;
  double stop_radius_m = 0.010;
  int stop_half_window_frames = 3;
  int stop_before_frames = 30;
  int stop_after_frames = 15;
  double stop_match_m = 0.05;
  double settle_tolerance_m = 0.015;
  // The piece's own departure: the end of its last rest before the release, a run of still
  // positions (every position within `stop_half_window_frames` within `stop_radius_m`, as for the
  // hand) within `rest_radius_m` of the initial position. The radius is wide because the hand
  // that closes on a piece hides part of it and its box shifts while it still rests (by up to 6.3
  // cm on the simulated demonstrations), while a lifted piece pauses 12 cm or more above its rest
  // (docs/imitation.md). A departure after which the track leaves `rest_radius_m` and comes back
  // within `pick_radius_m` of the initial position (the last pre-pick frame) is taken back: the
  // box jumped, the piece had not left ("mixture" then). A piece cannot leave before it is
  // grasped: where the grasp from the
  // hand's stops or approach lies more than `grasp_agree_frames` from the departure, the piece's
  // evidence wins and the grasp is the departure (`grasp_source` "departure"); 0: off.
  double rest_radius_m = 0.08;
  int grasp_agree_frames = 6;
  // The piece's place (`final`): off, the mean of its last `initial_frames` positions (a
  // neighbour placed later can move a piece's box); on, the mean of its first rest after the pick
  // (a run of still positions, as for the departure, in the post-place component, with at least
  // `initial_frames` frames where the hand is unseen or more than `place_clear_m` from the
  // piece's track: a hand that hides the placed piece holds its box still at the hand's; the
  // mean of those frames), falling back to the last frames, and a hand stop that starts before
  // the piece's departure (a rest) is not its release (it is the grasp's stop). On by default
  // (docs/imitation.md: side 3's order right again, no other recording worse).
  bool place_from_first_rest = true;
  double place_clear_m = 0.10;
  // The releases from the hand's stops match the grasp distances, found between the releases
  // before them; a late release found without the stops narrows the next piece's grasp search
  // (side 3: the octagon's nearest approach taken 0.30 m off). The stops' releases and the grasps
  // are found again from the new grasps, up to this many times, until no release changes; 1:
  // once.
  int release_rounds = 3;
};

// The frame counts of SegmentOptions are for 30 FPS: the same options at `fps` (each count
// scaled and rounded, at least 1; fps 0 or less: unchanged). imitate and segment both use it.
SegmentOptions AtFrameRate(SegmentOptions options, double fps);

enum class Phase { kBeforePick = 0, kMoving = 1, kAfterPlace = 2 };

struct ObjectSegmentation {
  std::string name;
  std::vector<int> component;  // per frame: the mixture component
  std::vector<Phase> phase;    // per frame
  int grasp = -1, release = -1;
  int grasp_nearest = -1;          // the frame of the hand's nearest approach (the stay's start)
  int release_mixture = -1;        // the mixture's release frame
  bool release_from_hand = false;  // release taken from the hand (its arrival or its stop)
  std::string release_source = "mixture";  // mixture, hand_arrival or hand_stop
  std::string grasp_source = "nearest";    // nearest, stay, hand_stop or departure
  // The first frame after the piece's last rest near its initial position ("rest"), or, where it
  // never rests there, after the last pre-pick frame of the mixture ("mixture").
  int departure = -1;
  std::string departure_source = "mixture";
  int settle = -1;  // the first frame of the piece's stay at its final position (-1: none)
  Eigen::Vector3d initial = Eigen::Vector3d::Zero(), final = Eigen::Vector3d::Zero();
  double grasp_distance_m = 0;  // hand to the initial position at the grasp frame
};

struct SkillStep {
  std::string skill;       // reach, grasp, move, release
  std::string object;      // its name
  int start = 0, end = 0;  // frames, inclusive
};

struct Segmentation {
  std::vector<ObjectSegmentation> objects;  // in grasp order
  std::vector<SkillStep> sequence;
};

// `hand` and every object trajectory have the same number of frames. Throws Error for too few
// frames, a hand never seen, an object that never moves (its first and last frames fall in the
// same component) or one released before any hand frame.
Segmentation Segment(const Trajectory& hand, const std::vector<Trajectory>& objects,
                     const SegmentOptions& options = {});

// segmentation.json, as `imitate` and `segment` write it: "order" (grasp order), per object
// "grasp_frame", "grasp_nearest_frame", "grasp_source", "release_frame",
// "release_mixture_frame", "release_from_hand", "release_source", "settle_frame",
// "departure_frame", "departure_source", "grasp_distance_m", "component" (per frame),
// "static_objects", and the "sequence" of {skill, object, start, end} (frames, inclusive). Names
// are JSON-escaped.
std::string SegmentationJson(const Segmentation& segmentation,
                             const std::vector<std::string>& static_objects);

}  // namespace cad2skill::segmentation
