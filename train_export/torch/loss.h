// YOLOv8-OBB training loss as Ultralytics' v8OBBLoss: the rotated task-aligned assigner, BCE for
// classes, probiou box loss and distribution focal loss (internal header: includes torch).
#pragma once

#include <torch/torch.h>

#include "train_export/torch/yolo_net.h"

namespace cad2skill::train_export {

// probiou of matching rows of two (..., 5) xywhr tensors; differentiable. Returns (...).
torch::Tensor ProbIouTorch(const torch::Tensor& a, const torch::Tensor& b, double eps = 1e-7);

struct AssignResult {
  torch::Tensor target_labels;  // (B, N) long
  torch::Tensor target_bboxes;  // (B, N, 5) xywhr in pixels
  torch::Tensor target_scores;  // (B, N, nc)
  torch::Tensor fg_mask;        // (B, N) bool
  torch::Tensor target_gt_idx;  // (B, N) long
};

// RotatedTaskAlignedAssigner(topk 10, alpha 0.5, beta 6), computed on the (gt, anchor) pairs
// whose anchor lies inside the gt box only (a few thousand, not B x M x N). pd_scores (B, N, nc)
// sigmoid, pd_bboxes (B, N, 5) pixels, anchors (N, 2) pixels, gt_labels (B, M, 1), gt_bboxes (B, M,
// 5) pixels, mask_gt (B, M, 1).
AssignResult AssignTargets(const torch::Tensor& pd_scores, const torch::Tensor& pd_bboxes,
                           const torch::Tensor& anchors, const torch::Tensor& gt_labels,
                           const torch::Tensor& gt_bboxes, const torch::Tensor& mask_gt,
                           int num_classes, int topk = 10, double alpha = 0.5, double beta = 6.0,
                           bool enlarge_small_boxes = false);

// The same assignment computed densely over (B, M, N) with tensor ops, as Ultralytics writes
// it: the reference the sparse AssignTargets is tested against (equal up to the order of ties).
AssignResult AssignTargetsDense(const torch::Tensor& pd_scores, const torch::Tensor& pd_bboxes,
                                const torch::Tensor& anchors, const torch::Tensor& gt_labels,
                                const torch::Tensor& gt_bboxes, const torch::Tensor& mask_gt,
                                int num_classes, int topk = 10, double alpha = 0.5,
                                double beta = 6.0, bool enlarge_small_boxes = false);

// Anchor centres inside rotated boxes: (B, M, N) bool.
torch::Tensor AnchorsInRotatedBoxes(const torch::Tensor& anchors, const torch::Tensor& gt_bboxes);

// Widths and heights of (B, M, 5) boxes below `min_px` set to `to_px`, where mask_gt (B, M, 1).
torch::Tensor EnlargeSmallBoxes(const torch::Tensor& gt_bboxes, const torch::Tensor& mask_gt,
                                double min_px, double to_px);

// The angle term for matching (K, 5) rows of predicted and target boxes: (K).
torch::Tensor AngleLoss(const torch::Tensor& pred, const torch::Tensor& target);

// Distribution focal loss for logits (K, reg_max) and targets (K) in [0, reg_max - 1).
torch::Tensor DistributionFocalLoss(const torch::Tensor& logits, const torch::Tensor& target,
                                    int reg_max);

struct LossGains {
  double box = 7.5, cls = 0.5, dfl = 1.5;
  // Ultralytics 8.4's angle term: sin^2(2 (pred - target)) with the angle difference wrapped to
  // half a turn, weighted by exp(-log(w / h)^2 / 9) (near-square boxes carry little angle), by
  // the target score and this gain. 0: off (v8's loss).
  double angle = 0.0;
  // Ultralytics 8.4's small-box rule: for the assigner's "anchor inside the box" test, a width or
  // height below the smallest stride (8 px) counts as twice that (16 px), so tiny pieces get
  // candidate anchors. Off: v8's rule.
  bool enlarge_small_boxes = false;
};

struct LossValue {
  torch::Tensor total;               // loss sum * batch size (what is back-propagated)
  double box = 0, cls = 0, dfl = 0;  // the terms after their gains, per image
  double angle = 0;
};

// targets: (M, 7) rows [image index in batch, class, cx, cy, w, h, angle] in input pixels.
LossValue ObbLoss(const YoloObbImpl& net, const HeadOutputs& out, const torch::Tensor& targets,
                  int image_size, const LossGains& gains = {});

}  // namespace cad2skill::train_export
