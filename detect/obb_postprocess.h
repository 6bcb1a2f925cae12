// The math of YOLOv8-OBB inference as Ultralytics 8.4 does it: letterbox geometry, decoding of
// the (1, 4 + nc + 1, N) output, probiou, rotated Fast-NMS, mapping boxes back to the image.
// No model runtime here (that is OnnxDetector's job); these are pure functions with pinned
// semantics.
#pragma once

#include <vector>

#include "core/oriented_box.h"

namespace cad2skill::detect {

// Where an image of size (w0, h0) lands in a letterboxed (W, H) input: scale r = min(H/h0,
// W/w0), resized to (round(w0 r), round(h0 r)) with round half to even (Python's round), padded
// with round(d/2 - 0.1) before and round(d/2 + 0.1) after.
struct Letterbox {
  double scale = 1;
  int resized_width = 0, resized_height = 0;
  int pad_left = 0, pad_top = 0, pad_right = 0, pad_bottom = 0;

  static Letterbox Compute(int image_width, int image_height, int input_width, int input_height);
  // As `yolo val` prepares images: first the long side is resized to the input size with
  // (min(ceil(w0 r0), S), min(ceil(h0 r0), S)), r0 = S / max(w0, h0), then letterboxed without
  // upscaling; boxes map back with the height gain h1 / h0, as Ultralytics' scale_boxes does.
  static Letterbox ComputeForValidation(int image_width, int image_height, int input_width,
                                        int input_height);
  // Input pixels to original image pixels: subtract the padding, divide by r.
  Eigen::Vector2d ToImage(const Eigen::Vector2d& input_xy) const;
  Eigen::Vector2d ToInput(const Eigen::Vector2d& image_xy) const;
};

struct Detection {
  OrientedBox box;  // pixels of the original image; angle in [0, pi), width >= height
  int class_id = 0;
  float confidence = 0;
};

// probiou of two boxes: each a Gaussian with covariance R diag(w^2/12, h^2/12) R^T, the
// Bhattacharyya distance clamped to [1e-7, 100], IoU = 1 - sqrt(1 - exp(-bd) + 1e-7).
double ProbIou(const OrientedBox& a, const OrientedBox& b);

// Ultralytics' regularize_rboxes: width >= height (swapping them adds pi/2 to the angle), angle
// taken modulo pi.
OrientedBox Regularize(const OrientedBox& box);

// Rotated Fast-NMS: boxes sorted by score, a box is dropped when any higher-scored box (kept or
// not) overlaps it with probiou >= iou_threshold. Returns the kept indices, best first.
std::vector<int> FastNmsRotated(const std::vector<OrientedBox>& boxes,
                                const std::vector<float>& scores, double iou_threshold);

struct DecodeOptions {
  float conf = 0.25f;  // candidates need a score strictly above this
  double iou = 0.7;
  int max_det = 300;
  bool multi_label = false;  // one candidate per class above conf (validation) instead of best
};

// Decodes a channel-major (4 + nc + 1, N) output of boxes in input pixels (cx, cy, w, h), class
// scores (already sigmoid) and angle (radians), then per-class offset NMS and mapping back
// through the letterbox.
std::vector<Detection> DecodeObb(const float* output, int num_classes, int num_anchors,
                                 const Letterbox& letterbox, const DecodeOptions& options);

// The plain detect contract (4 + nc, N): axis-aligned boxes, greedy NMS with box IoU
// (torchvision.ops.nms, as Ultralytics uses for detect models); angle 0 in the result.
std::vector<Detection> DecodeAxisAligned(const float* output, int num_classes, int num_anchors,
                                         const Letterbox& letterbox, const DecodeOptions& options);

}  // namespace cad2skill::detect
