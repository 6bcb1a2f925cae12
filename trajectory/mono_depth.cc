#include "trajectory/mono_depth.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "detect/onnx_model.h"

namespace cad2skill::trajectory {

struct MonoDepthModel::Net {
  cv::dnn::Net net;
};

MonoDepthModel::MonoDepthModel(const MonoDepthOptions& options) : options_(options) {
  if (options.output != "depth" && options.output != "inverse_depth")
    throw Error(
        fmt::format("depth model output '{}': expected depth or inverse_depth", options.output));
  detect::OnnxModel model = detect::OnnxModel::Load(options.model);
  const detect::OnnxModelInfo info = model.Info();
  if (info.inputs.size() != 1 || info.inputs[0].shape.size() != 4 || info.inputs[0].shape[1] != 3)
    throw Error(fmt::format("{}: expected one (1, 3, H, W) input, got {}", options.model.string(),
                            info.Describe()));
  const auto& shape = info.inputs[0].shape;
  if (shape[2] > 0 && shape[3] > 0) {  // a static input fixes the size
    options_.input_height = static_cast<int>(shape[2]);
    options_.input_width = static_cast<int>(shape[3]);
  }
  for (const auto& line : model.PatchForOpenCv()) log::Info("{}: {}", options.model.string(), line);
  const std::string bytes = model.Serialize();
  net_ = std::make_unique<Net>();
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  try {
    net_->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: OpenCV DNN cannot load the model ({}): {}", options.model.string(),
                            info.Describe(), e.what()));
  }
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
}

MonoDepthModel::~MonoDepthModel() = default;
MonoDepthModel::MonoDepthModel(MonoDepthModel&&) noexcept = default;

Image<float> MonoDepthModel::Predict(const Image<std::uint8_t>& rgb) const {
  if (rgb.channels() != 3) throw Error("depth model: the frame is not RGB");
  const cv::Mat frame(rgb.height(), rgb.width(), CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat resized, f;
  cv::resize(frame, resized, cv::Size(options_.input_width, options_.input_height), 0, 0,
             cv::INTER_AREA);
  resized.convertTo(f, CV_32FC3, 1.0 / 255.0);
  f -= cv::Scalar(options_.mean[0], options_.mean[1], options_.mean[2]);
  cv::divide(f, cv::Scalar(options_.std[0], options_.std[1], options_.std[2]), f);
  const cv::Mat blob = cv::dnn::blobFromImage(f);  // HWC -> 1 x 3 x H x W, RGB kept
  cv::Mat out;
  try {
    net_->net.setInput(blob);
    out = net_->net.forward();
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: forward pass failed: {}", options_.model.string(), e.what()));
  }
  int h = 0, w = 0;
  if (out.dims == 3 && out.size[0] == 1) {
    h = out.size[1];
    w = out.size[2];
  } else if (out.dims == 4 && out.size[0] == 1 && out.size[1] == 1) {
    h = out.size[2];
    w = out.size[3];
  } else {
    std::string shape;
    for (int i = 0; i < out.dims; ++i) shape += (i ? " x " : "") + std::to_string(out.size[i]);
    throw Error(fmt::format("{}: output is {}, not one image (1 x H x W or 1 x 1 x H x W)",
                            options_.model.string(), shape));
  }
  const cv::Mat map(h, w, CV_32F, out.ptr<float>());
  cv::Mat full;
  cv::resize(map, full, cv::Size(rgb.width(), rgb.height()), 0, 0, cv::INTER_LINEAR);
  Image<float> result(rgb.width(), rgb.height(), 1);
  for (int y = 0; y < full.rows; ++y) std::copy_n(full.ptr<float>(y), full.cols, &result.at(0, y));
  return result;
}

Image<float> MonoDepthModel::MetricDepth(const Image<std::uint8_t>& rgb,
                                         const Image<float>& sensor_depth_m, MetricFit* fit) const {
  return ScaleToMetric(Predict(rgb), sensor_depth_m, options_.output == "inverse_depth", options_,
                       fit);
}

Image<float> ScaleToMetric(const Image<float>& prediction, const Image<float>& sensor, bool inverse,
                           const MonoDepthOptions& options, MetricFit* fit_out) {
  if (prediction.width() != sensor.width() || prediction.height() != sensor.height())
    throw Error(fmt::format("depth model: prediction {}x{} against depth {}x{}", prediction.width(),
                            prediction.height(), sensor.width(), sensor.height()));
  std::vector<std::size_t> valid;
  for (std::size_t i = 0; i < sensor.size(); ++i) {
    const float z = sensor.data()[i], p = prediction.data()[i];
    if (z > 0 && std::isfinite(z) && std::isfinite(p)) valid.push_back(i);
  }
  if (static_cast<int>(valid.size()) < options.min_points)
    throw Error(
        fmt::format("depth model: {} valid depths in the frame, {} needed to scale the "
                    "prediction to metres",
                    valid.size(), options.min_points));
  if (static_cast<int>(valid.size()) > options.max_points) {  // even subsample
    std::vector<std::size_t> sub;
    const double step = static_cast<double>(valid.size()) / options.max_points;
    for (int k = 0; k < options.max_points; ++k)
      sub.push_back(valid[static_cast<std::size_t>(k * step)]);
    valid.swap(sub);
  }
  const auto target = [&](std::size_t i) {
    const double z = sensor.data()[i];
    return inverse ? 1.0 / z : z;
  };
  double a = 1, b = 0;
  std::vector<std::size_t> use = valid;
  for (int pass = 0; pass < 2; ++pass) {
    double sp = 0, st = 0, spp = 0, spt = 0;
    for (std::size_t i : use) {
      const double p = prediction.data()[i], t = target(i);
      sp += p;
      st += t;
      spp += p * p;
      spt += p * t;
    }
    const double m = static_cast<double>(use.size());
    const double var = spp - sp * sp / m;
    if (!(var > 1e-12 * m)) {  // a flat prediction: scale only
      a = sp != 0 ? st / sp : 0;
      b = 0;
    } else {
      a = (spt - sp * st / m) / var;
      b = (st - a * sp) / m;
    }
    if (pass == 1) break;
    std::vector<double> r;
    for (std::size_t i : use) r.push_back(std::abs(a * prediction.data()[i] + b - target(i)));
    std::vector<double> sorted = r;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                     sorted.end());
    const double mad = sorted[sorted.size() / 2];
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < use.size(); ++k)
      if (r[k] <= 3 * mad * 1.4826 + 1e-9) kept.push_back(use[k]);
    if (static_cast<int>(kept.size()) >= options.min_points) use.swap(kept);
  }
  Image<float> out(prediction.width(), prediction.height(), 1, 0.0f);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double v = a * prediction.data()[i] + b;
    const double z = inverse ? (v > 0 ? 1.0 / v : 0.0) : v;
    out.data()[i] = z > 0 && std::isfinite(z) ? static_cast<float>(z) : 0.0f;
  }
  if (fit_out) {
    double se = 0;
    for (std::size_t i : use) {
      const double d = out.data()[i] - sensor.data()[i];
      se += d * d;
    }
    *fit_out = {a, b, static_cast<int>(use.size()),
                std::sqrt(se / static_cast<double>(use.size()))};
  }
  return out;
}

}  // namespace cad2skill::trajectory
