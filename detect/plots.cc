#include "detect/plots.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill::detect {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5,
          cv::Scalar color = {0, 0, 0}, int thickness = 1) {
  cv::putText(img, s, at, kFont, scale, color, thickness, cv::LINE_AA);
}

}  // namespace

void WriteImageFile(const std::filesystem::path& path, const cv::Mat& img) {
  std::vector<unsigned char> buf;
  const std::string ext = path.extension().string();
  std::vector<int> params;
  if (ext == ".jpg" || ext == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, 92};
  if (!cv::imencode(ext, img, buf, params)) throw Error("cannot encode " + path.string());
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

cv::Scalar ClassColor(int class_id) {
  static const cv::Scalar kColors[] = {
      {56, 56, 255},  {151, 157, 255}, {31, 112, 255}, {29, 178, 255},
      {49, 210, 207}, {10, 249, 72},   {23, 204, 146}, {134, 219, 61},
      {211, 188, 0},  {209, 114, 0},   {255, 149, 0},  {255, 56, 0},
      {236, 24, 0},   {132, 56, 255},  {82, 0, 133},   {203, 56, 255}};
  return kColors[static_cast<std::size_t>(std::abs(class_id)) % std::size(kColors)];
}

cv::Mat PlotLines(const std::vector<double>& x, const std::vector<Series>& series,
                  const std::string& title, const std::string& x_label, const std::string& y_label,
                  double y_min, double y_max) {
  const int W = 1000, H = 620, left = 80, right = 260, top = 50, bottom = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = W - left - right, ph = H - top - bottom;
  double x_min = x.empty() ? 0 : *std::min_element(x.begin(), x.end());
  double x_max = x.empty() ? 1 : *std::max_element(x.begin(), x.end());
  if (x_max <= x_min) x_max = x_min + 1;
  if (y_max <= y_min) y_max = y_min + 1;
  const auto px = [&](double v) {
    return left + static_cast<int>(std::lround((v - x_min) / (x_max - x_min) * pw));
  };
  const auto py = [&](double v) {
    const double c = std::clamp(v, y_min, y_max);
    return top + ph - static_cast<int>(std::lround((c - y_min) / (y_max - y_min) * ph));
  };
  for (int k = 0; k <= 5; ++k) {
    const double xv = x_min + (x_max - x_min) * k / 5, yv = y_min + (y_max - y_min) * k / 5;
    cv::line(img, {px(xv), top}, {px(xv), top + ph}, {225, 225, 225}, 1);
    cv::line(img, {left, py(yv)}, {left + pw, py(yv)}, {225, 225, 225}, 1);
    Text(img, fmt::format("{:.3g}", xv), {px(xv) - 14, top + ph + 20}, 0.45);
    Text(img, fmt::format("{:.3g}", yv), {left - 50, py(yv) + 5}, 0.45);
  }
  cv::rectangle(img, {left, top}, {left + pw, top + ph}, {0, 0, 0}, 1);
  int baseline = 0;
  const cv::Size title_size = cv::getTextSize(title, kFont, 0.7, 2, &baseline);
  Text(img, title, {left + pw / 2 - title_size.width / 2, 28}, 0.7, {0, 0, 0}, 2);
  Text(img, x_label, {left + pw / 2 - 40, H - 20}, 0.55);
  Text(img, y_label, {8, top - 10}, 0.5);
  int legend_y = top + 10;
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.y[i])) pts.emplace_back(px(x[i]), py(s.y[i]));
    if (s.points) {
      for (const auto& p : pts)
        cv::circle(img, p, std::max(1, s.thickness / 2), s.color, cv::FILLED, cv::LINE_AA);
      cv::circle(img, {left + pw + 27, legend_y}, std::max(2, s.thickness / 2), s.color, cv::FILLED,
                 cv::LINE_AA);
    } else {
      if (pts.size() >= 2) cv::polylines(img, pts, false, s.color, s.thickness, cv::LINE_AA);
      cv::line(img, {left + pw + 15, legend_y}, {left + pw + 40, legend_y}, s.color, s.thickness);
    }
    Text(img, s.label, {left + pw + 48, legend_y + 5}, 0.45);
    legend_y += 22;
  }
  return img;
}

cv::Mat PlotPrCurve(const MetricsSummary& s, const std::string& title) {
  std::vector<Series> series;
  std::vector<double> mean(s.x.size(), 0.0);
  for (std::size_t k = 0; k < s.classes.size(); ++k) {
    series.push_back({fmt::format("{} {:.3f}", s.classes[k].name, s.classes[k].Ap50()),
                      s.pr_curve[k], ClassColor(s.classes[k].class_id), 1});
    for (std::size_t i = 0; i < mean.size(); ++i)
      mean[i] += s.pr_curve[k][i] / static_cast<double>(s.classes.size());
  }
  series.push_back({fmt::format("all classes {:.3f} mAP@0.5", s.map50), mean, {255, 0, 0}, 3});
  return PlotLines(s.x, series, title, "Recall", "Precision", 0, 1);
}

cv::Mat PlotConfusionMatrix(const std::vector<std::vector<int>>& m,
                            const std::vector<std::string>& names) {
  const int n = static_cast<int>(m.size());
  const int cell = std::clamp(560 / std::max(n, 1), 28, 90);
  const int left = 150, top = 80;
  cv::Mat img(top + n * cell + 160, std::max(left + n * cell + 40, 560), CV_8UC3,
              cv::Scalar(255, 255, 255));
  std::vector<std::string> labels = names;
  labels.push_back("background");
  for (int col = 0; col < n; ++col) {
    double total = 0;
    for (int row = 0; row < n; ++row)
      total += m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)];
    for (int row = 0; row < n; ++row) {
      const int v = m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)];
      const double f = total > 0 ? v / total : 0.0;
      const cv::Scalar color(255 - 200 * f, 255 - 150 * f, 255 - 30 * f);
      const cv::Rect r(left + col * cell, top + row * cell, cell, cell);
      cv::rectangle(img, r, color, cv::FILLED);
      cv::rectangle(img, r, {200, 200, 200}, 1);
      if (v > 0)
        Text(img, std::to_string(v), {r.x + cell / 2 - 10, r.y + cell / 2 + 5}, 0.45,
             f > 0.6 ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0));
    }
  }
  for (int k = 0; k < n; ++k) {
    Text(img, labels[static_cast<std::size_t>(k)], {8, top + k * cell + cell / 2 + 5}, 0.45);
    cv::Mat label_img(24, 140, CV_8UC3, cv::Scalar(255, 255, 255));
    int base = 0;
    const int tw =
        cv::getTextSize(labels[static_cast<std::size_t>(k)], kFont, 0.45, 1, &base).width;
    Text(label_img, labels[static_cast<std::size_t>(k)], {std::max(2, 138 - tw), 17}, 0.45);
    cv::Mat rotated;
    cv::rotate(label_img, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const cv::Rect dst(left + k * cell + cell / 2 - 12, top + n * cell + 5, rotated.cols,
                       rotated.rows);
    if (dst.x + dst.width <= img.cols && dst.y + dst.height <= img.rows) rotated.copyTo(img(dst));
  }
  Text(img, "Confusion matrix", {10, 30}, 0.7, {0, 0, 0}, 2);
  Text(img, "columns: true class, rows: predicted; colour: column fraction", {10, 56}, 0.45);
  return img;
}

}  // namespace cad2skill::detect
