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

// RotatedTaskAlignedAssigner(topk 10, alpha 0.5, beta 6). pd_scores (B, N, nc) sigmoid,
// pd_bboxes (B, N, 5) pixels, anchors (N, 2) pixels, gt_labels (B, M, 1), gt_bboxes (B, M, 5)
// pixels, mask_gt (B, M, 1).
AssignResult AssignTargets(const torch::Tensor& pd_scores, const torch::Tensor& pd_bboxes,
                           const torch::Tensor& anchors, const torch::Tensor& gt_labels,
                           const torch::Tensor& gt_bboxes, const torch::Tensor& mask_gt,
                           int num_classes, int topk = 10, double alpha = 0.5, double beta = 6.0);

// Anchor centres inside rotated boxes: (B, M, N) bool.
torch::Tensor AnchorsInRotatedBoxes(const torch::Tensor& anchors, const torch::Tensor& gt_bboxes);

// Distribution focal loss for logits (K, reg_max) and targets (K) in [0, reg_max - 1).
torch::Tensor DistributionFocalLoss(const torch::Tensor& logits, const torch::Tensor& target,
                                    int reg_max);

struct LossGains {
  double box = 7.5, cls = 0.5, dfl = 1.5;
};

struct LossValue {
  torch::Tensor total;               // loss sum * batch size (what is back-propagated)
  double box = 0, cls = 0, dfl = 0;  // the three terms after their gains, per image
};

// targets: (M, 7) rows [image index in batch, class, cx, cy, w, h, angle] in input pixels.
LossValue ObbLoss(const YoloObbImpl& net, const HeadOutputs& out, const torch::Tensor& targets,
                  int image_size, const LossGains& gains = {});

}  // namespace cad2skill::train_export
