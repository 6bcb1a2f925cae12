// PNG plots of validation results, drawn with OpenCV: the precision-recall curve and the
// confusion matrix, laid out like Ultralytics' PR_curve.png and confusion_matrix.png.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "detect/metrics.h"

namespace cad2skill::detect {

cv::Mat PlotPrCurve(const MetricsSummary& summary, const std::string& title);
// Columns normalised (each true class sums to 1), counts printed in the cells.
cv::Mat PlotConfusionMatrix(const std::vector<std::vector<int>>& matrix,
                            const std::vector<std::string>& names);

// A line chart of several series against x; shared by the training curves.
struct Series {
  std::string label;
  std::vector<double> y;
  cv::Scalar color;
  int thickness = 2;
  bool points = false;  // markers at the finite values instead of a line
};
cv::Mat PlotLines(const std::vector<double>& x, const std::vector<Series>& series,
                  const std::string& title, const std::string& x_label, const std::string& y_label,
                  double y_min, double y_max);

// Encodes an image by the file's extension (.png, .jpg at quality 92) and writes it atomically.
void WriteImageFile(const std::filesystem::path& path, const cv::Mat& image);

// Distinct colours for class ids (BGR).
cv::Scalar ClassColor(int class_id);

}  // namespace cad2skill::detect
