// Detection metrics as `yolo val` computes them (Ultralytics 8.4): matching at ten IoU
// thresholds, AP by 101-point interpolation, P and R at the confidence where the smoothed mean F1
// peaks, and the confusion matrix.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "detect/obb_postprocess.h"

namespace cad2skill::detect {

constexpr int kNumIouThresholds = 10;  // 0.50, 0.55, ..., 0.95
double IouThreshold(int index);

struct LabelBox {
  OrientedBox box;  // pixels of the image
  int class_id = 0;
};

enum class IouKind { kProb, kPolygon };

// IoU of two oriented boxes: probiou, or the exact area IoU of the two rectangles (DOTA style).
double BoxIou(const OrientedBox& a, const OrientedBox& b, IouKind kind);
double PolygonIou(const OrientedBox& a, const OrientedBox& b);

// For predictions in descending confidence order: correct[i][t] when prediction i matches a label
// of its class at threshold t. Per threshold, pairs with IoU >= t are sorted by IoU, each
// prediction keeps its best label, and a label claimed by several predictions goes to the
// highest-confidence one (Ultralytics' match_predictions). `label_match`, if given: per label,
// the prediction that matches it at IoU 0.5, or -1.
std::vector<std::array<bool, kNumIouThresholds>> MatchPredictions(
    const std::vector<Detection>& predictions, const std::vector<LabelBox>& labels, IouKind kind,
    std::vector<int>* label_match = nullptr);

// Label sizes for the recall-by-size table: the square root of a label box's area in pixels,
// binned at these edges (< 8, 8-16, 16-32, 32-64, >= 64 px).
inline constexpr std::array<double, 4> kSizeEdgesPx = {8, 16, 32, 64};
constexpr int kNumSizeBins = static_cast<int>(kSizeEdgesPx.size()) + 1;
int SizeBin(const OrientedBox& box);

// Labels per size bin, and those a prediction of their class matches at IoU 0.5: at the
// confidence where the mean F1 peaks (where P and R are read) and at any confidence (what bounds
// the AP50 of the bin's labels).
struct SizeRecall {
  std::array<int, kNumSizeBins> instances{}, found_at_best{}, found{};
};

// AP of one precision/recall curve: envelope, 101-point interpolation, trapezoid rule.
double ComputeAp(const std::vector<double>& recall, const std::vector<double>& precision);

struct ClassMetrics {
  int class_id = 0;
  std::string name;
  int images = 0;     // images with at least one label of the class
  int instances = 0;  // labels of the class
  double precision = 0, recall = 0, f1 = 0;
  std::array<double, kNumIouThresholds> ap{};
  double Ap50() const { return ap[0]; }
  double Ap50To95() const;
};

struct MetricsSummary {
  std::vector<ClassMetrics> classes;  // only classes present in the labels
  int images = 0, instances = 0;
  double precision = 0, recall = 0, map50 = 0, map75 = 0, map50_95 = 0;
  double best_confidence = 0;  // where the smoothed mean F1 peaks
  // Curves on 1000 points of x = linspace(0, 1): per class, P/R/F1 against confidence and the
  // precision envelope against recall at IoU 0.5.
  std::vector<double> x;
  std::vector<std::vector<double>> p_curve, r_curve, f1_curve, pr_curve;
  // Recall by label size: per class (as `classes`) and over all classes.
  std::vector<SizeRecall> size_recall;
  SizeRecall size_recall_all;
  // Ultralytics 8.4's fitness (the best epoch): mAP50-95 alone (8.3 weighted 0.1 mAP50 +
  // 0.9 mAP50-95).
  double Fitness() const { return map50_95; }
};

// Accumulates images, then computes the summary. Predictions of each image in descending
// confidence order (as NMS returns them; AddImage sorts stably otherwise).
class DetectionMetrics {
 public:
  DetectionMetrics(std::vector<std::string> names, IouKind kind = IouKind::kProb);
  void AddImage(std::vector<Detection> predictions, const std::vector<LabelBox>& labels);
  MetricsSummary Compute() const;
  // (nc + 1) x (nc + 1), rows predicted class (last: background), columns true class (last:
  // background), at confidence 0.25 and IoU 0.45 as Ultralytics' ConfusionMatrix.
  const std::vector<std::vector<int>>& confusion() const { return confusion_; }
  const std::vector<std::string>& names() const { return names_; }

 private:
  void UpdateConfusion(const std::vector<Detection>& predictions,
                       const std::vector<LabelBox>& labels);
  std::vector<std::string> names_;
  IouKind kind_;
  std::vector<std::array<bool, kNumIouThresholds>> correct_;
  std::vector<float> confidence_;
  std::vector<int> predicted_class_;
  std::vector<int> target_class_;
  // Per label: its size bin and the confidence of the prediction matching it at IoU 0.5 (-1:
  // none).
  std::vector<int> target_size_bin_;
  std::vector<float> target_match_confidence_;
  std::vector<int> images_with_class_;
  int images_ = 0;
  std::vector<std::vector<int>> confusion_;
};

// Ultralytics' smooth(): box filter of fraction f with edge padding.
std::vector<double> SmoothBox(const std::vector<double>& y, double fraction);

}  // namespace cad2skill::detect
