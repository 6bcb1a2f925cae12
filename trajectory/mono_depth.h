// An optional monocular depth model (ONNX, run by OpenCV DNN) for detections whose sensor depth
// is invalid (the paper used GLPN). Its prediction is relative: per frame it is fitted to the
// frame's valid sensor depths (least squares, then again without the outliers beyond 3 median
// absolute deviations) and so made metric:
//   output "depth":          Z = scale * prediction + shift   (GLPN, DPT on metric data)
//   output "inverse_depth":  1 / Z = scale * prediction + shift   (MiDaS-style disparity)
// The network takes 1 x 3 x H x W RGB in [0, 1], normalised by mean and std, and returns
// 1 x H' x W' or 1 x 1 x H' x W', resized to the frame bilinearly.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>

#include "core/image.h"

namespace cad2skill::trajectory {

struct MonoDepthOptions {
  std::filesystem::path model;
  int input_width = 640, input_height = 480;
  std::string output = "depth";                                               // or "inverse_depth"
  std::array<double, 3> mean{0.485, 0.456, 0.406}, std{0.229, 0.224, 0.225};  // ImageNet
  int min_points = 50;     // valid sensor depths needed for the fit
  int max_points = 20000;  // subsampled beyond this
};

struct MetricFit {
  double scale = 0, shift = 0;
  int points = 0;    // used in the final fit
  double rms_m = 0;  // of the fitted depths against the sensor's, on those points
};

class MonoDepthModel {
 public:
  // Throws Error naming the file when it cannot be read or is not a loadable ONNX model.
  explicit MonoDepthModel(const MonoDepthOptions& options);
  ~MonoDepthModel();
  MonoDepthModel(MonoDepthModel&&) noexcept;

  // The raw prediction at the frame's size; `rgb` is 8-bit RGB. Throws Error for an output that
  // is not one image.
  Image<float> Predict(const Image<std::uint8_t>& rgb) const;
  // Predict, then the fit to `sensor_depth_m` (metres, 0/NaN invalid), returned dense and metric
  // (0 where the fit gives a non-positive depth). Throws Error when the frame has fewer than
  // min_points valid depths.
  Image<float> MetricDepth(const Image<std::uint8_t>& rgb, const Image<float>& sensor_depth_m,
                           MetricFit* fit = nullptr) const;
  const MonoDepthOptions& options() const { return options_; }

 private:
  struct Net;
  MonoDepthOptions options_;
  std::unique_ptr<Net> net_;
};

// The fit alone: prediction and sensor depth of one frame (same size).
Image<float> ScaleToMetric(const Image<float>& prediction, const Image<float>& sensor_depth_m,
                           bool inverse, const MonoDepthOptions& options, MetricFit* fit);

}  // namespace cad2skill::trajectory
