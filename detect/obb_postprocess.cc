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

// Ultralytics' centred padding: round(d/2 - 0.1) before, round(d/2 + 0.1) after.
void CentrePadding(Letterbox& l, int W, int H) {
  const double dw = (W - l.resized_width) / 2.0, dh = (H - l.resized_height) / 2.0;
  l.pad_left = RoundHalfEven(dw - 0.1);
  l.pad_right = RoundHalfEven(dw + 0.1);
  l.pad_top = RoundHalfEven(dh - 0.1);
  l.pad_bottom = RoundHalfEven(dh + 0.1);
}

}  // namespace

Letterbox Letterbox::Compute(int w0, int h0, int W, int H) {
  Letterbox l;
  l.scale = std::min(static_cast<double>(H) / h0, static_cast<double>(W) / w0);
  l.resized_width = RoundHalfEven(w0 * l.scale);
  l.resized_height = RoundHalfEven(h0 * l.scale);
  CentrePadding(l, W, H);
  return l;
}

Letterbox Letterbox::ComputeForValidation(int w0, int h0, int W, int H) {
  const int S = std::min(W, H);
  const double r0 = static_cast<double>(S) / std::max(w0, h0);
  Letterbox l;
  l.resized_width = w0;
  l.resized_height = h0;
  if (std::max(w0, h0) != S) {
    l.resized_width = std::min(static_cast<int>(std::ceil(w0 * r0)), S);
    l.resized_height = std::min(static_cast<int>(std::ceil(h0 * r0)), S);
  }
  l.scale = static_cast<double>(l.resized_height) / h0;
  CentrePadding(l, W, H);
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
    bool drop = false;
    for (std::size_t m = 0; m < k && !drop; ++m) {
      drop = ProbIou(boxes[order[m]], boxes[order[k]]) >= iou_threshold;
    }
    if (!drop) keep.push_back(order[k]);
  }
  return keep;
}

namespace {

double AxisAlignedIou(const OrientedBox& a, const OrientedBox& b) {
  const double ax0 = a.center.x() - a.width / 2, ax1 = a.center.x() + a.width / 2;
  const double ay0 = a.center.y() - a.height / 2, ay1 = a.center.y() + a.height / 2;
  const double bx0 = b.center.x() - b.width / 2, bx1 = b.center.x() + b.width / 2;
  const double by0 = b.center.y() - b.height / 2, by1 = b.center.y() + b.height / 2;
  const double iw = std::max(0.0, std::min(ax1, bx1) - std::max(ax0, bx0));
  const double ih = std::max(0.0, std::min(ay1, by1) - std::max(ay0, by0));
  const double inter = iw * ih;
  const double uni = a.width * a.height + b.width * b.height - inter;
  return uni > 0 ? inter / uni : 0.0;
}

// Greedy NMS (torchvision.ops.nms): a box is dropped only by a kept, higher-scored box.
std::vector<int> GreedyNms(const std::vector<OrientedBox>& boxes, const std::vector<float>& scores,
                           double iou_threshold) {
  std::vector<int> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return scores[i] > scores[j]; });
  std::vector<int> keep;
  for (int k : order) {
    bool drop = false;
    for (int m : keep) {
      if (AxisAlignedIou(boxes[static_cast<std::size_t>(m)], boxes[static_cast<std::size_t>(k)]) >
          iou_threshold) {
        drop = true;
        break;
      }
    }
    if (!drop) keep.push_back(k);
  }
  return keep;
}

struct Candidate {
  OrientedBox box;
  float score;
  int class_id;
  int order;  // position in anchor/class order, for stable ties
};

std::vector<Detection> Decode(const float* out, int nc, int n, bool obb, const Letterbox& letterbox,
                              const DecodeOptions& options) {
  constexpr std::size_t kMaxNms = 30000;  // Ultralytics' cap on boxes entering NMS
  std::vector<Candidate> cands;
  const auto at = [&](int row, int i) { return out[static_cast<std::size_t>(row) * n + i]; };
  for (int i = 0; i < n; ++i) {
    OrientedBox b;
    b.center = {at(0, i), at(1, i)};
    b.width = at(2, i);
    b.height = at(3, i);
    b.angle_rad = obb ? at(4 + nc, i) : 0.0;
    if (options.multi_label) {
      for (int c = 0; c < nc; ++c) {
        if (at(4 + c, i) > options.conf)
          cands.push_back({b, at(4 + c, i), c, static_cast<int>(cands.size())});
      }
    } else {
      int best = 0;
      for (int c = 1; c < nc; ++c) {
        if (at(4 + c, i) > at(4 + best, i)) best = c;
      }
      if (nc > 0 && at(4 + best, i) > options.conf)
        cands.push_back({b, at(4 + best, i), best, static_cast<int>(cands.size())});
    }
  }
  if (cands.size() > kMaxNms) {
    std::stable_sort(cands.begin(), cands.end(),
                     [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    cands.resize(kMaxNms);
  }
  // Class-aware NMS. Ultralytics shifts each class by 7680 px so classes never overlap; running
  // NMS per class is the same computation without the O(n^2) cross-class pairs.
  std::vector<std::vector<int>> by_class(static_cast<std::size_t>(std::max(nc, 1)));
  for (std::size_t k = 0; k < cands.size(); ++k)
    by_class[static_cast<std::size_t>(cands[k].class_id)].push_back(static_cast<int>(k));
  std::vector<int> kept;
  for (const auto& members : by_class) {
    std::vector<OrientedBox> boxes;
    std::vector<float> scores;
    for (int k : members) {
      boxes.push_back(cands[static_cast<std::size_t>(k)].box);
      scores.push_back(cands[static_cast<std::size_t>(k)].score);
    }
    const auto keep =
        obb ? FastNmsRotated(boxes, scores, options.iou) : GreedyNms(boxes, scores, options.iou);
    for (int m : keep) kept.push_back(members[static_cast<std::size_t>(m)]);
  }
  std::stable_sort(kept.begin(), kept.end(), [&](int a, int b) {
    const auto& ca = cands[static_cast<std::size_t>(a)];
    const auto& cb = cands[static_cast<std::size_t>(b)];
    return ca.score != cb.score ? ca.score > cb.score : ca.order < cb.order;
  });
  if (static_cast<int>(kept.size()) > options.max_det)
    kept.resize(static_cast<std::size_t>(options.max_det));
  std::vector<Detection> dets;
  for (int k : kept) {
    const Candidate& c = cands[static_cast<std::size_t>(k)];
    Detection d;
    OrientedBox b = obb ? Regularize(c.box) : c.box;
    b.center = letterbox.ToImage(b.center);
    b.width /= letterbox.scale;
    b.height /= letterbox.scale;
    d.box = b;
    d.class_id = c.class_id;
    d.confidence = c.score;
    dets.push_back(d);
  }
  return dets;
}

}  // namespace

std::vector<Detection> DecodeObb(const float* out, int nc, int n, const Letterbox& letterbox,
                                 const DecodeOptions& options) {
  return Decode(out, nc, n, true, letterbox, options);
}

std::vector<Detection> DecodeAxisAligned(const float* out, int nc, int n,
                                         const Letterbox& letterbox, const DecodeOptions& options) {
  return Decode(out, nc, n, false, letterbox, options);
}

}  // namespace cad2skill::detect
