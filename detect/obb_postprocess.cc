#include "detect/obb_postprocess.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

namespace cad2skill::detect {
namespace {

// Python's round(): half to even.
int RoundHalfEven(double v) { return static_cast<int>(std::nearbyint(v)); }

struct Cov {
  double a, b, c;
};

Cov Covariance(const OrientedBox& box) {
  const double a = box.width * box.width / 12.0, b = box.height * box.height / 12.0;
  const double cs = std::cos(box.angle_rad), sn = std::sin(box.angle_rad);
  return {a * cs * cs + b * sn * sn, a * sn * sn + b * cs * cs, (a - b) * cs * sn};
}

}  // namespace

Letterbox Letterbox::Compute(int w0, int h0, int W, int H) {
  Letterbox l;
  l.scale = std::min(static_cast<double>(H) / h0, static_cast<double>(W) / w0);
  l.resized_width = RoundHalfEven(w0 * l.scale);
  l.resized_height = RoundHalfEven(h0 * l.scale);
  const double dw = (W - l.resized_width) / 2.0, dh = (H - l.resized_height) / 2.0;
  l.pad_left = RoundHalfEven(dw - 0.1);
  l.pad_right = RoundHalfEven(dw + 0.1);
  l.pad_top = RoundHalfEven(dh - 0.1);
  l.pad_bottom = RoundHalfEven(dh + 0.1);
  return l;
}

Eigen::Vector2d Letterbox::ToImage(const Eigen::Vector2d& p) const {
  return {(p.x() - pad_left) / scale, (p.y() - pad_top) / scale};
}

Eigen::Vector2d Letterbox::ToInput(const Eigen::Vector2d& p) const {
  return {p.x() * scale + pad_left, p.y() * scale + pad_top};
}

double ProbIou(const OrientedBox& box1, const OrientedBox& box2) {
  constexpr double kEps = 1e-7;
  const Cov c1 = Covariance(box1), c2 = Covariance(box2);
  const double x1 = box1.center.x(), y1 = box1.center.y();
  const double x2 = box2.center.x(), y2 = box2.center.y();
  const double a = c1.a + c2.a, b = c1.b + c2.b, c = c1.c + c2.c;
  const double det = a * b - c * c;
  const double t1 = ((a * (y1 - y2) * (y1 - y2) + b * (x1 - x2) * (x1 - x2)) / (det + kEps)) * 0.25;
  const double t2 = ((c * (x2 - x1) * (y1 - y2)) / (det + kEps)) * 0.5;
  const double d1 = std::max(0.0, c1.a * c1.b - c1.c * c1.c);
  const double d2 = std::max(0.0, c2.a * c2.b - c2.c * c2.c);
  const double t3 = std::log(det / (4 * std::sqrt(d1 * d2) + kEps) + kEps) * 0.5;
  const double bd = std::clamp(t1 + t2 + t3, kEps, 100.0);
  const double hd = std::sqrt(1.0 - std::exp(-bd) + kEps);
  return 1.0 - hd;
}

OrientedBox Regularize(const OrientedBox& box) {
  OrientedBox r = box;
  if (r.width < r.height) {
    std::swap(r.width, r.height);
    r.angle_rad += std::numbers::pi / 2;
  }
  r.angle_rad = std::fmod(r.angle_rad, std::numbers::pi);
  if (r.angle_rad < 0) r.angle_rad += std::numbers::pi;
  return r;
}

std::vector<int> FastNmsRotated(const std::vector<OrientedBox>& boxes,
                                const std::vector<float>& scores, double iou_threshold) {
  std::vector<int> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return scores[i] > scores[j]; });
  std::vector<int> keep;
  for (std::size_t k = 0; k < order.size(); ++k) {
    double max_iou = 0;
    for (std::size_t m = 0; m < k; ++m) {
      max_iou = std::max(max_iou, ProbIou(boxes[order[m]], boxes[order[k]]));
    }
    if (max_iou < iou_threshold) keep.push_back(order[k]);
  }
  return keep;
}

std::vector<Detection> DecodeObb(const float* out, int nc, int n, const Letterbox& letterbox,
                                 const DecodeOptions& options) {
  constexpr double kMaxWh = 7680;  // class offset for class-aware NMS, as Ultralytics
  std::vector<OrientedBox> boxes, offset_boxes;
  std::vector<float> scores;
  std::vector<int> classes;
  const auto at = [&](int row, int i) { return out[static_cast<std::size_t>(row) * n + i]; };
  for (int i = 0; i < n; ++i) {
    OrientedBox b;
    b.center = {at(0, i), at(1, i)};
    b.width = at(2, i);
    b.height = at(3, i);
    b.angle_rad = at(4 + nc, i);
    const auto add = [&](int c, float s) {
      boxes.push_back(b);
      OrientedBox shifted = b;
      shifted.center += Eigen::Vector2d::Constant(c * kMaxWh);
      offset_boxes.push_back(shifted);
      scores.push_back(s);
      classes.push_back(c);
    };
    if (options.multi_label) {
      for (int c = 0; c < nc; ++c) {
        if (at(4 + c, i) > options.conf) add(c, at(4 + c, i));
      }
    } else {
      int best = 0;
      for (int c = 1; c < nc; ++c) {
        if (at(4 + c, i) > at(4 + best, i)) best = c;
      }
      if (nc > 0 && at(4 + best, i) > options.conf) add(best, at(4 + best, i));
    }
  }
  std::vector<int> keep = FastNmsRotated(offset_boxes, scores, options.iou);
  if (static_cast<int>(keep.size()) > options.max_det)
    keep.resize(static_cast<std::size_t>(options.max_det));
  std::vector<Detection> dets;
  for (int k : keep) {
    Detection d;
    OrientedBox b = Regularize(boxes[static_cast<std::size_t>(k)]);
    b.center = letterbox.ToImage(b.center);
    b.width /= letterbox.scale;
    b.height /= letterbox.scale;
    d.box = b;
    d.class_id = classes[static_cast<std::size_t>(k)];
    d.confidence = scores[static_cast<std::size_t>(k)];
    dets.push_back(d);
  }
  return dets;
}

}  // namespace cad2skill::detect
