#include "detect/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "detect/run.h"
#include "tests/support/oriented_boxes.h"

namespace cad2skill::detect {
namespace {

OrientedBox Box(double cx, double cy, double w, double h, double angle = 0) {
  return cad2skill::testing::Obb(cx, cy, w, h, angle);
}

Detection Det(const OrientedBox& b, int c, float conf) {
  Detection d;
  d.box = b;
  d.class_id = c;
  d.confidence = conf;
  return d;
}

TEST(ComputeAp, HandComputedCurves) {
  // One TP out of two labels: precision 1 up to recall 0.5, then nothing. The 101-point
  // trapezoid gives 49 full steps and a half step down to 0 at recall 0.5.
  EXPECT_NEAR(ComputeAp({0.5}, {1.0}), 0.495, 1e-12);
  // Everything found: Ultralytics' familiar 0.995 (the last point, recall 1, reads 0).
  EXPECT_NEAR(ComputeAp({1.0}, {1.0}), 0.995, 1e-12);
  // TP, duplicate (FP), TP: recall 0.5, 0.5, 1; precision 1, 0.5, 2/3; envelope 1 then 2/3.
  const double expected =
      0.49 + (1 + 2.0 / 3) / 2 * 0.01 + 49 * (2.0 / 3) * 0.01 + (2.0 / 3) / 2 * 0.01;
  EXPECT_NEAR(ComputeAp({0.5, 0.5, 1.0}, {1.0, 0.5, 2.0 / 3}), expected, 1e-12);
  EXPECT_NEAR(ComputeAp({}, {}), 0.0, 1e-12);
}

TEST(PolygonIou, OverlappingSquares) {
  EXPECT_NEAR(PolygonIou(Box(0, 0, 2, 2), Box(1, 0, 2, 2)), 2.0 / 6.0, 1e-6);
  EXPECT_NEAR(PolygonIou(Box(0, 0, 2, 2), Box(10, 0, 2, 2)), 0.0, 1e-12);
  EXPECT_NEAR(PolygonIou(Box(3, 3, 4, 2, 0.3), Box(3, 3, 4, 2, 0.3)), 1.0, 1e-5);
}

TEST(MatchPredictions, BestLabelThenHighestConfidence) {
  // Two labels; both predictions overlap label 1 best. The first (higher confidence) takes it;
  // the second does not fall back to label 0 (Ultralytics' matching is not greedy).
  const std::vector<LabelBox> labels = {{Box(0, 0, 10, 10), 0}, {Box(3, 0, 10, 10), 0}};
  const std::vector<Detection> preds = {Det(Box(3, 0, 10, 10), 0, 0.9f),
                                        Det(Box(2, 0, 10, 10), 0, 0.8f)};
  const auto correct = MatchPredictions(preds, labels, IouKind::kProb);
  ASSERT_EQ(correct.size(), 2u);
  EXPECT_TRUE(correct[0][0]);
  EXPECT_FALSE(correct[1][0]);
  // A prediction of another class never matches.
  const auto other = MatchPredictions({Det(Box(0, 0, 10, 10), 1, 0.9f)}, labels, IouKind::kProb);
  EXPECT_FALSE(other[0][0]);
  // Thresholds: an offset box matches at 0.5 but not at 0.95.
  const double iou = ProbIou(Box(0, 0, 10, 10), Box(1.5, 0, 10, 10));
  ASSERT_GT(iou, 0.5);
  ASSERT_LT(iou, 0.95);
  const auto partial =
      MatchPredictions({Det(Box(1.5, 0, 10, 10), 0, 0.5f)}, {labels[0]}, IouKind::kProb);
  for (int t = 0; t < kNumIouThresholds; ++t)
    EXPECT_EQ(partial[0][static_cast<std::size_t>(t)], iou >= IouThreshold(t)) << t;
}

TEST(DetectionMetrics, DuplicatesTiesAndMaxF1) {
  DetectionMetrics metrics({"a", "b"});
  // Image 1: two labels of class a: TP (0.9), duplicate of it (0.8), TP (0.7).
  metrics.AddImage({Det(Box(10, 10, 8, 4), 0, 0.9f), Det(Box(10, 10, 8, 4), 0, 0.8f),
                    Det(Box(40, 10, 8, 4), 0, 0.7f)},
                   {{Box(10, 10, 8, 4), 0}, {Box(40, 10, 8, 4), 0}});
  const MetricsSummary s = metrics.Compute();
  ASSERT_EQ(s.classes.size(), 1u);  // class b has no labels: not evaluated
  EXPECT_EQ(s.classes[0].name, "a");
  EXPECT_EQ(s.classes[0].images, 1);
  EXPECT_EQ(s.classes[0].instances, 2);
  const double expected =
      0.49 + (1 + 2.0 / 3) / 2 * 0.01 + 49 * (2.0 / 3) * 0.01 + (2.0 / 3) / 2 * 0.01;
  EXPECT_NEAR(s.classes[0].ap[0], expected, 1e-9);
  EXPECT_NEAR(s.map50, expected, 1e-9);
  EXPECT_NEAR(s.map50_95, expected, 1e-9);  // exact boxes match at every threshold
  // Below confidence 0.7 all three count: P = 2/3, R = 1 (the best smoothed F1).
  EXPECT_NEAR(s.precision, 2.0 / 3, 1e-6);
  EXPECT_NEAR(s.recall, 1.0, 1e-6);
  EXPECT_EQ(s.images, 1);
  EXPECT_EQ(s.instances, 2);
}

TEST(DetectionMetrics, ConfidenceTiesKeepPredictionOrder) {
  // A TP and an FP at the same confidence: the stable order (as NMS returned them) decides.
  DetectionMetrics first_tp({"a"});
  first_tp.AddImage({Det(Box(10, 10, 8, 4), 0, 0.5f), Det(Box(60, 60, 8, 4), 0, 0.5f)},
                    {{Box(10, 10, 8, 4), 0}});
  DetectionMetrics first_fp({"a"});
  first_fp.AddImage({Det(Box(60, 60, 8, 4), 0, 0.5f), Det(Box(10, 10, 8, 4), 0, 0.5f)},
                    {{Box(10, 10, 8, 4), 0}});
  EXPECT_NEAR(first_tp.Compute().map50, ComputeAp({1.0, 1.0}, {1.0, 0.5}), 1e-12);
  EXPECT_NEAR(first_fp.Compute().map50, ComputeAp({0.0, 1.0}, {0.0, 0.5}), 1e-12);
  EXPECT_NEAR(first_tp.Compute().map50, 0.995, 1e-9);
  EXPECT_NEAR(first_fp.Compute().map50, 0.4975, 1e-9);
}

TEST(DetectionMetrics, PrecisionAndRecallAtBestF1) {
  // An FP at 0.9 and a TP at 0.5 for one label: below 0.5, P = 0.5 and R = 1 (F1 2/3), the
  // plateau where the smoothed mean F1 peaks.
  DetectionMetrics m({"a"});
  m.AddImage({Det(Box(80, 80, 8, 4), 0, 0.9f), Det(Box(10, 10, 8, 4), 0, 0.5f)},
             {{Box(10, 10, 8, 4), 0}});
  const auto s = m.Compute();
  EXPECT_NEAR(s.precision, 0.5, 1e-9);
  EXPECT_NEAR(s.recall, 1.0, 1e-9);
  EXPECT_LT(s.best_confidence, 0.5);
  // No predictions: AP 0, P 0, R 0.
  DetectionMetrics none({"a"});
  none.AddImage({}, {{Box(10, 10, 8, 4), 0}});
  const auto z = none.Compute();
  EXPECT_EQ(z.map50, 0.0);
  EXPECT_EQ(z.precision, 0.0);
  EXPECT_EQ(z.recall, 0.0);
}

TEST(SizeBin, SquareRootOfTheAreaAgainstTheEdges) {
  EXPECT_EQ(SizeBin(Box(0, 0, 5, 5)), 0);
  EXPECT_EQ(SizeBin(Box(0, 0, 8, 8)), 1);  // an edge opens the next bin
  EXPECT_EQ(SizeBin(Box(0, 0, 12, 12)), 1);
  EXPECT_EQ(SizeBin(Box(0, 0, 100, 10)), 2);  // side 31.6
  EXPECT_EQ(SizeBin(Box(0, 0, 40, 40, 0.7)), 3);
  EXPECT_EQ(SizeBin(Box(0, 0, 64, 64)), 4);
}

TEST(DetectionMetrics, RecallBySize) {
  // Class a: a 5 px label missed (only a wrong-class prediction on it), a 20 px label found at
  // 0.9, a 100 px label found at 0.02; class b: a 40 px label found at 0.8.
  DetectionMetrics m({"a", "b"});
  m.AddImage({Det(Box(10, 10, 5, 5), 1, 0.9f), Det(Box(50, 50, 20, 20), 0, 0.9f),
              Det(Box(400, 400, 40, 40), 1, 0.8f), Det(Box(200, 200, 100, 100), 0, 0.02f)},
             {{Box(10, 10, 5, 5), 0},
              {Box(50, 50, 20, 20), 0},
              {Box(200, 200, 100, 100), 0},
              {Box(400, 400, 40, 40), 1}});
  m.AddImage({}, {{Box(30, 30, 12, 12), 1}});  // a 12 px label of b, missed
  const MetricsSummary s = m.Compute();
  ASSERT_EQ(s.size_recall.size(), 2u);
  const SizeRecall& a = s.size_recall[0];
  const SizeRecall& b = s.size_recall[1];
  EXPECT_THAT(a.instances, ::testing::ElementsAre(1, 0, 1, 0, 1));
  EXPECT_THAT(a.found, ::testing::ElementsAre(0, 0, 1, 0, 1));
  EXPECT_THAT(b.instances, ::testing::ElementsAre(0, 1, 0, 1, 0));
  EXPECT_THAT(b.found, ::testing::ElementsAre(0, 0, 0, 1, 0));
  EXPECT_THAT(s.size_recall_all.instances, ::testing::ElementsAre(1, 1, 1, 1, 1));
  EXPECT_THAT(s.size_recall_all.found, ::testing::ElementsAre(0, 0, 1, 1, 1));
  // At the best-F1 confidence: what was found at or above it.
  ASSERT_LT(s.best_confidence, 0.8);
  EXPECT_EQ(a.found_at_best[2], 1);
  EXPECT_EQ(b.found_at_best[3], 1);
  EXPECT_EQ(a.found_at_best[4], s.best_confidence <= 0.02 ? 1 : 0);
  // The found labels at any confidence are the recall the AP curve ends at.
  EXPECT_NEAR(s.r_curve[0][0], 2.0 / 3, 1e-9);
  EXPECT_NEAR(s.r_curve[1][0], 1.0 / 2, 1e-9);

  const std::string table = FormatSizeRecallTable(s);
  EXPECT_THAT(table, ::testing::HasSubstr("<8"));
  EXPECT_THAT(table, ::testing::HasSubstr("8-16"));
  EXPECT_THAT(table, ::testing::HasSubstr(">=64"));
  EXPECT_THAT(table, ::testing::HasSubstr("0.00/0.00 (1)"));  // the missed 5 px label
  EXPECT_THAT(table, ::testing::HasSubstr("1.00/1.00 (1)"));
}

TEST(DetectionMetrics, ConfusionMatrix) {
  DetectionMetrics m({"a", "b"});
  m.AddImage({Det(Box(10, 10, 8, 4), 1, 0.9f),   // class b on an a: confusion b <- a
              Det(Box(60, 60, 8, 4), 0, 0.8f),   // nothing there: background FP
              Det(Box(30, 30, 8, 4), 1, 0.3f),   // correct b
              Det(Box(30, 30, 8, 4), 0, 0.2f)},  // under conf 0.25: ignored
             {{Box(10, 10, 8, 4), 0}, {Box(30, 30, 8, 4), 1}});
  m.AddImage({}, {{Box(10, 10, 8, 4), 0}});  // missed: background FN
  const auto& c = m.confusion();
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[1][0], 1);
  EXPECT_EQ(c[1][1], 1);
  EXPECT_EQ(c[0][2], 1);
  EXPECT_EQ(c[2][0], 1);
  int total = 0;
  for (const auto& row : c)
    for (int v : row) total += v;
  EXPECT_EQ(total, 4);
}

TEST(SmoothBox, EdgePaddedBoxFilter) {
  std::vector<double> y(1000, 0.0);
  y[500] = 101.0;
  const auto s = SmoothBox(y, 0.1);
  ASSERT_EQ(s.size(), 1000u);
  EXPECT_NEAR(s[500], 1.0, 1e-12);
  EXPECT_NEAR(s[450], 1.0, 1e-12);
  EXPECT_NEAR(s[449], 0.0, 1e-12);
}

}  // namespace
}  // namespace cad2skill::detect
