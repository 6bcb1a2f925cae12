// The hand from RGB-D with no learned model (`imitate --hand auto`). A recording starts, and
// usually ends, without the hand in view: those frames give the static scene, per pixel the
// median of the valid depths, their robust spread and the median colour. A pixel is foreground
// when it is nearer than the static scene by more than max(min_gap_m, noise_sigmas x the pixel's
// spread); where the sensor has no depth (the hand loses half of it to motion and edges), when
// its colour differs from the static colour by more than a shadow would. With a model of the end
// too (the pieces in their new places), foreground must be nearer than both, so pieces that
// moved are not foreground. The arm is the largest foreground region that touches the image
// border; its far end is the extremity away from where it enters; the hand is the arm's part
// within hand_extent_m of that end, and the hand point its centroid. Nothing depends on a skin
// colour: colour is compared with the static scene only.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/image.h"
#include "core/oriented_box.h"

namespace cad2skill::trajectory {

struct ForegroundOptions {
  double background_s = 0.5;  // at most this long at each end builds a static model
  int min_background_frames = 3;
  double min_gap_m = 0.012;  // nearer than the static scene by at least this
  double noise_sigmas = 4;   // and by this many of the pixel's own spread
  int color_threshold = 60;  // sum of |RGB| differences (0-765) where depth is missing
  // ... and where the static scene had depth in every frame: a reading lost there is itself a
  // sign of something in front (a moving hand loses its depth), so a small change suffices.
  int dropout_color_threshold = 15;
  double min_area_fraction = 0.003;  // a region smaller than this share of the image is noise
  int border_px = 3;                 // a region this near the edge enters from outside
  double join_fraction = 0.025;      // regions closer than this share of the width are one
  double hand_extent_m = 0.20;       // the hand: the arm within this of its far end
  // The sensor sees the hand's surface; its centre lies about half its thickness behind.
  double hand_depth_offset_m = 0.01;
  // Pixels inside the pieces' boxes are never the arm. Off by default: a box over the hand (a
  // false detection on the fingers, a piece the fingers cover as they release it) cuts the hand's
  // end away and moves the hand point back along the arm (docs/imitation.md, "The pieces' boxes
  // kept in the hand's foreground").
  bool ignore_piece_boxes = false;
  double moved_camera_fraction = 0.3;  // static pixels that changed: the camera moved
};

struct RgbdFrame {
  Image<std::uint8_t> rgb;  // 3 channels
  Image<float> depth_m;     // 0 or NaN: no reading
};

// Per pixel over a set of frames: the median of the valid depths (0 where fewer than half are
// valid), 1.4826 x their median absolute deviation, whether every frame had depth there, and the
// median of each colour channel.
struct StaticScene {
  Image<float> depth_m, sigma_m;
  Image<std::uint8_t> stable;  // 1: valid depth in every frame
  Image<std::uint8_t> rgb;
  int frames = 0;
};
StaticScene BuildStaticScene(const std::vector<RgbdFrame>& frames);

// 255 where the frame is foreground against every model (nearer than each by the margin, or,
// without depth, a colour change that is not a shadow: any change above
// dropout_color_threshold where the model's depth was stable, above color_threshold elsewhere),
// 0 elsewhere; boxes in `ignore` cleared.
Image<std::uint8_t> ForegroundMask(const RgbdFrame& frame,
                                   const std::vector<const StaticScene*>& models,
                                   const ForegroundOptions& options,
                                   const std::vector<OrientedBox>& ignore = {});

// The frame's depth where it is nearer than every model by the margin, 0 elsewhere: the depths
// that belong to what is in front (the mask's closing and colour rule add pixels whose depth is
// the table's).
Image<float> NearerDepth(const RgbdFrame& frame, const std::vector<const StaticScene*>& models,
                         const ForegroundOptions& options);

struct ArmRegion {
  bool found = false;
  int area_px = 0;
  Eigen::Vector2d entry = Eigen::Vector2d::Zero();    // mean of its pixels at the border
  Eigen::Vector2d far_end = Eigen::Vector2d::Zero();  // its extremity away from the entry
  Eigen::Vector2d hand = Eigen::Vector2d::Zero();     // centroid of the hand part
  OrientedBox hand_box;                               // minimum-area box of the hand part
  double hand_depth_m = 0;  // median nearer depth of the hand part + hand_depth_offset_m; NaN: none
};

// The largest region of `mask` that touches the border (area >= min_area_fraction), its entry,
// far end (mean of its 1% of pixels farthest from the entry) and hand part (pixels within
// fx * hand_extent_m / Z of the far end, Z the depth there).
ArmRegion FindArm(const Image<std::uint8_t>& mask, const Image<float>& depth_m,
                  const CameraIntrinsics& camera, const ForegroundOptions& options);

struct ForegroundHandTrack {
  std::vector<ArmRegion> frames;
  int start_background_frames = 0;  // hand-free frames at the start that made the static model
  int end_background_frames = 0;    // and at the end (0: no model of the end)
  int first_arm_frame = -1, last_arm_frame = -1;
  int arm_frames = 0;
};

using RgbdOfFrame = std::function<RgbdFrame(int)>;
using BoxesOfFrame = std::function<std::vector<OrientedBox>(int)>;

// The whole recording. Throws Error naming `what` (the recording) when the first frames are not
// hand-free (the arm already in view, or no depth there), when the static scene changes as if
// the camera had moved, or when no arm ever enters.
ForegroundHandTrack TrackHandByForeground(int frames, double fps, const RgbdOfFrame& frame,
                                          const CameraIntrinsics& camera,
                                          const ForegroundOptions& options,
                                          const BoxesOfFrame& piece_boxes, const std::string& what);

}  // namespace cad2skill::trajectory
