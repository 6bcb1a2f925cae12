#include "detect/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace cad2skill::detect {
namespace {

constexpr double kEps = 1e-16;

// numpy.interp: xp ascending (repeats allowed; the last of equal xp wins), clamped outside.
double Interp(double x, const std::vector<double>& xp, const std::vector<double>& fp, double left,
              double right) {
  if (xp.empty()) return left;
  if (x < xp.front()) return left;
  if (x > xp.back()) return right;
  if (x == xp.back()) return fp.back();
  const auto j =
      static_cast<std::size_t>(std::upper_bound(xp.begin(), xp.end(), x) - xp.begin()) - 1;
  const double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
  return slope * (x - xp[j]) + fp[j];
}

std::vector<double> Linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = a + (b - a) * i / (n - 1);
  return v;
}

// Trapezoid rule.
double Trapz(const std::vector<double>& y, const std::vector<double>& x) {
  double s = 0;
  for (std::size_t i = 1; i < x.size(); ++i) s += (x[i] - x[i - 1]) * (y[i] + y[i - 1]) / 2;
  return s;
}

// Sentinel-padded recall and precision envelope (Ultralytics 8.4's compute_ap): the curve drops
// to precision 0 at the last reached recall, so nothing past it earns credit.
void Envelope(const std::vector<double>& recall, const std::vector<double>& precision,
              std::vector<double>& mrec, std::vector<double>& mpre) {
  mrec.assign(1, 0.0);
  mrec.insert(mrec.end(), recall.begin(), recall.end());
  mrec.push_back(recall.empty() ? 1.0 : recall.back());
  mrec.push_back(1.0);
  mpre.assign(1, 1.0);
  mpre.insert(mpre.end(), precision.begin(), precision.end());
  mpre.push_back(0.0);
  mpre.push_back(0.0);
  for (std::size_t i = mpre.size() - 1; i-- > 0;) mpre[i] = std::max(mpre[i], mpre[i + 1]);
}

}  // namespace

double IouThreshold(int index) { return 0.5 + 0.05 * index; }

double ClassMetrics::Ap50To95() const {
  return std::accumulate(ap.begin(), ap.end(), 0.0) / kNumIouThresholds;
}

double PolygonIou(const OrientedBox& a, const OrientedBox& b) {
  std::vector<cv::Point2f> pa, pb, inter;
  for (const auto& c : a.Corners())
    pa.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  for (const auto& c : b.Corners())
    pb.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  const double area_a = a.Area(), area_b = b.Area();
  if (area_a <= 0 || area_b <= 0) return 0.0;
  const double overlap = cv::intersectConvexConvex(pa, pb, inter, true);
  const double uni = area_a + area_b - std::max(0.0, overlap);
  return uni > 0 ? std::max(0.0, overlap) / uni : 0.0;
}

double BoxIou(const OrientedBox& a, const OrientedBox& b, IouKind kind) {
  return kind == IouKind::kProb ? ProbIou(a, b) : PolygonIou(a, b);
}

int SizeBin(const OrientedBox& box) {
  const double side = std::sqrt(std::max(0.0, box.Area()));
  return static_cast<int>(std::upper_bound(kSizeEdgesPx.begin(), kSizeEdgesPx.end(), side) -
                          kSizeEdgesPx.begin());
}

std::vector<std::array<bool, kNumIouThresholds>> MatchPredictions(
    const std::vector<Detection>& preds, const std::vector<LabelBox>& labels, IouKind kind,
    std::vector<int>* label_match) {
  std::vector<std::array<bool, kNumIouThresholds>> correct(preds.size());
  for (auto& c : correct) c.fill(false);
  if (label_match) label_match->assign(labels.size(), -1);
  if (preds.empty() || labels.empty()) return correct;
  // iou[l][p], zero across classes.
  std::vector<std::vector<double>> iou(labels.size(), std::vector<double>(preds.size(), 0.0));
  for (std::size_t l = 0; l < labels.size(); ++l)
    for (std::size_t p = 0; p < preds.size(); ++p)
      if (labels[l].class_id == preds[p].class_id)
        iou[l][p] = BoxIou(labels[l].box, preds[p].box, kind);
  for (int t = 0; t < kNumIouThresholds; ++t) {
    const double threshold = IouThreshold(t);
    // Each prediction's best label (ties: the later label, as numpy's reversed argsort).
    std::vector<int> best(preds.size(), -1);
    for (std::size_t p = 0; p < preds.size(); ++p) {
      double best_iou = -1;
      for (std::size_t l = 0; l < labels.size(); ++l) {
        if (iou[l][p] >= threshold && iou[l][p] >= best_iou) {
          best_iou = iou[l][p];
          best[p] = static_cast<int>(l);
        }
      }
    }
    // Each label goes to the first (highest-confidence) prediction that picked it.
    std::vector<bool> taken(labels.size(), false);
    for (std::size_t p = 0; p < preds.size(); ++p) {
      if (best[p] < 0 || taken[static_cast<std::size_t>(best[p])]) continue;
      taken[static_cast<std::size_t>(best[p])] = true;
      correct[p][static_cast<std::size_t>(t)] = true;
      if (t == 0 && label_match)
        (*label_match)[static_cast<std::size_t>(best[p])] = static_cast<int>(p);
    }
  }
  return correct;
}

double ComputeAp(const std::vector<double>& recall, const std::vector<double>& precision) {
  if (recall.empty()) return 0.0;  // a class without predictions (Ultralytics skips it: AP 0)
  std::vector<double> mrec, mpre;
  Envelope(recall, precision, mrec, mpre);
  const auto x = Linspace(0, 1, 101);
  std::vector<double> y(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    y[i] = Interp(x[i], mrec, mpre, mpre.front(), mpre.back());
  return Trapz(y, x);
}

std::vector<double> SmoothBox(const std::vector<double>& y, double fraction) {
  if (y.empty()) return y;
  const int nf =
      static_cast<int>(std::nearbyint(static_cast<double>(y.size()) * fraction * 2)) / 2 + 1;
  const int pad = nf / 2;
  std::vector<double> yp;
  yp.insert(yp.end(), static_cast<std::size_t>(pad), y.front());
  yp.insert(yp.end(), y.begin(), y.end());
  yp.insert(yp.end(), static_cast<std::size_t>(pad), y.back());
  std::vector<double> out(yp.size() - static_cast<std::size_t>(nf) + 1);
  for (std::size_t i = 0; i < out.size(); ++i) {
    double s = 0;
    for (int k = 0; k < nf; ++k) s += yp[i + static_cast<std::size_t>(k)];
    out[i] = s / nf;
  }
  return out;
}

DetectionMetrics::DetectionMetrics(std::vector<std::string> names, IouKind kind)
    : names_(std::move(names)),
      kind_(kind),
      images_with_class_(names_.size(), 0),
      confusion_(names_.size() + 1, std::vector<int>(names_.size() + 1, 0)) {}

void DetectionMetrics::AddImage(std::vector<Detection> preds, const std::vector<LabelBox>& labels) {
  const int nc = static_cast<int>(names_.size());
  for (const auto& l : labels)
    if (l.class_id < 0 || l.class_id >= nc)
      throw Error("label class " + std::to_string(l.class_id) + " is outside the model's " +
                  std::to_string(nc) + " classes");
  std::stable_sort(preds.begin(), preds.end(), [](const Detection& a, const Detection& b) {
    return a.confidence > b.confidence;
  });
  ++images_;
  std::vector<bool> present(names_.size(), false);
  for (const auto& l : labels) {
    target_class_.push_back(l.class_id);
    present[static_cast<std::size_t>(l.class_id)] = true;
  }
  for (std::size_t c = 0; c < present.size(); ++c) images_with_class_[c] += present[c] ? 1 : 0;
  std::vector<int> label_match;
  const auto correct = MatchPredictions(preds, labels, kind_, &label_match);
  for (std::size_t l = 0; l < labels.size(); ++l) {
    target_size_bin_.push_back(SizeBin(labels[l].box));
    target_match_confidence_.push_back(
        label_match[l] < 0 ? -1.f : preds[static_cast<std::size_t>(label_match[l])].confidence);
  }
  for (std::size_t i = 0; i < preds.size(); ++i) {
    correct_.push_back(correct[i]);
    confidence_.push_back(preds[i].confidence);
    predicted_class_.push_back(preds[i].class_id);
  }
  UpdateConfusion(preds, labels);
}

void DetectionMetrics::UpdateConfusion(const std::vector<Detection>& all_preds,
                                       const std::vector<LabelBox>& labels) {
  constexpr float kConf = 0.25f;
  constexpr double kIou = 0.45;
  const auto nc = names_.size();
  std::vector<Detection> preds;
  for (const auto& p : all_preds)
    if (p.confidence > kConf) preds.push_back(p);
  if (labels.empty()) {
    for (const auto& p : preds) ++confusion_[static_cast<std::size_t>(p.class_id)][nc];
    return;
  }
  struct Match {
    int label, pred;
    double iou;
  };
  std::vector<Match> matches;
  for (std::size_t l = 0; l < labels.size(); ++l)
    for (std::size_t p = 0; p < preds.size(); ++p) {
      const double iou = BoxIou(labels[l].box, preds[p].box, kind_);
      if (iou > kIou) matches.push_back({static_cast<int>(l), static_cast<int>(p), iou});
    }
  // Best IoU first; one match per prediction, then one per label.
  std::stable_sort(matches.begin(), matches.end(),
                   [](const Match& a, const Match& b) { return a.iou > b.iou; });
  std::vector<Match> kept;
  std::vector<bool> pred_used(preds.size(), false), label_used(labels.size(), false);
  for (const auto& m : matches) {
    if (pred_used[static_cast<std::size_t>(m.pred)]) continue;
    pred_used[static_cast<std::size_t>(m.pred)] = true;
    kept.push_back(m);
  }
  std::vector<int> label_to_pred(labels.size(), -1);
  for (const auto& m : kept) {
    if (label_used[static_cast<std::size_t>(m.label)]) continue;
    label_used[static_cast<std::size_t>(m.label)] = true;
    label_to_pred[static_cast<std::size_t>(m.label)] = m.pred;
  }
  std::vector<bool> pred_matched(preds.size(), false);
  for (std::size_t l = 0; l < labels.size(); ++l) {
    const auto gc = static_cast<std::size_t>(labels[l].class_id);
    if (label_to_pred[l] >= 0) {
      pred_matched[static_cast<std::size_t>(label_to_pred[l])] = true;
      ++confusion_[static_cast<std::size_t>(
          preds[static_cast<std::size_t>(label_to_pred[l])].class_id)][gc];
    } else {
      ++confusion_[nc][gc];
    }
  }
  for (std::size_t p = 0; p < preds.size(); ++p)
    if (!pred_matched[p]) ++confusion_[static_cast<std::size_t>(preds[p].class_id)][nc];
}

MetricsSummary DetectionMetrics::Compute() const {
  MetricsSummary s;
  s.images = images_;
  s.instances = static_cast<int>(target_class_.size());
  s.x = Linspace(0, 1, 1000);
  // Predictions by descending confidence (stable for ties).
  std::vector<std::size_t> order(confidence_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return confidence_[a] > confidence_[b]; });
  std::vector<int> counts(names_.size(), 0);
  for (int c : target_class_) ++counts[static_cast<std::size_t>(c)];
  for (std::size_t c = 0; c < names_.size(); ++c) {
    if (counts[c] == 0) continue;
    ClassMetrics m;
    m.class_id = static_cast<int>(c);
    m.name = names_[c];
    m.instances = counts[c];
    m.images = images_with_class_[c];
    std::vector<double> p_curve(s.x.size(), 0.0), r_curve(s.x.size(), 0.0), pr(s.x.size(), 0.0);
    std::vector<double> neg_conf;
    std::array<std::vector<double>, kNumIouThresholds> recall, precision;
    std::array<double, kNumIouThresholds> tpc{}, fpc{};
    for (std::size_t k : order) {
      if (predicted_class_[k] != static_cast<int>(c)) continue;
      neg_conf.push_back(-static_cast<double>(confidence_[k]));
      for (int t = 0; t < kNumIouThresholds; ++t) {
        const auto ti = static_cast<std::size_t>(t);
        (correct_[k][ti] ? tpc[ti] : fpc[ti]) += 1;
        recall[ti].push_back(tpc[ti] / (m.instances + kEps));
        precision[ti].push_back(tpc[ti] / (tpc[ti] + fpc[ti]));
      }
    }
    if (!neg_conf.empty()) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        r_curve[i] = Interp(-s.x[i], neg_conf, recall[0], 0.0, recall[0].back());
        p_curve[i] = Interp(-s.x[i], neg_conf, precision[0], 1.0, precision[0].back());
      }
      for (int t = 0; t < kNumIouThresholds; ++t)
        m.ap[static_cast<std::size_t>(t)] =
            ComputeAp(recall[static_cast<std::size_t>(t)], precision[static_cast<std::size_t>(t)]);
      std::vector<double> mrec, mpre;
      Envelope(recall[0], precision[0], mrec, mpre);
      for (std::size_t i = 0; i < s.x.size(); ++i)
        pr[i] = Interp(s.x[i], mrec, mpre, mpre.front(), mpre.back());
    }
    std::vector<double> f1(s.x.size());
    for (std::size_t i = 0; i < s.x.size(); ++i)
      f1[i] = 2 * p_curve[i] * r_curve[i] / (p_curve[i] + r_curve[i] + kEps);
    s.p_curve.push_back(p_curve);
    s.r_curve.push_back(r_curve);
    s.f1_curve.push_back(f1);
    s.pr_curve.push_back(pr);
    s.classes.push_back(m);
  }
  if (s.classes.empty()) return s;
  std::vector<double> mean_f1(s.x.size(), 0.0);
  for (const auto& f : s.f1_curve)
    for (std::size_t i = 0; i < f.size(); ++i)
      mean_f1[i] += f[i] / static_cast<double>(s.f1_curve.size());
  const auto smoothed = SmoothBox(mean_f1, 0.1);
  const auto best = static_cast<std::size_t>(std::max_element(smoothed.begin(), smoothed.end()) -
                                             smoothed.begin());
  s.best_confidence = s.x[best];
  const double n = static_cast<double>(s.classes.size());
  for (std::size_t k = 0; k < s.classes.size(); ++k) {
    auto& m = s.classes[k];
    m.precision = s.p_curve[k][best];
    m.recall = s.r_curve[k][best];
    m.f1 = s.f1_curve[k][best];
    s.precision += m.precision / n;
    s.recall += m.recall / n;
    s.map50 += m.ap[0] / n;
    s.map75 += m.ap[5] / n;
    s.map50_95 += m.Ap50To95() / n;
  }
  // Recall by label size, at the best-F1 confidence and at any.
  std::vector<int> row_of_class(names_.size(), -1);
  for (std::size_t k = 0; k < s.classes.size(); ++k)
    row_of_class[static_cast<std::size_t>(s.classes[k].class_id)] = static_cast<int>(k);
  s.size_recall.assign(s.classes.size(), SizeRecall{});
  for (std::size_t l = 0; l < target_class_.size(); ++l) {
    SizeRecall& r = s.size_recall[static_cast<std::size_t>(
        row_of_class[static_cast<std::size_t>(target_class_[l])])];
    const auto bin = static_cast<std::size_t>(target_size_bin_[l]);
    const float conf = target_match_confidence_[l];
    for (SizeRecall* t : {&r, &s.size_recall_all}) {
      ++t->instances[bin];
      if (conf >= 0) ++t->found[bin];
      if (conf >= 0 && conf >= s.best_confidence) ++t->found_at_best[bin];
    }
  }
  return s;
}

}  // namespace cad2skill::detect
