// Runs a YOLOv8 ONNX model (OBB or plain detect) through OpenCV DNN: loads and patches the file,
// checks the output contract, letterboxes the image as Ultralytics does, decodes detections.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "detect/obb_postprocess.h"
#include "detect/onnx_model.h"

namespace cad2skill::detect {

enum class ModelTask { kObb, kDetect };
std::string TaskName(ModelTask task);

// How an image becomes the network input: as `yolo predict` does (one letterbox with linear
// resize) or as `yolo val` does (long side resized first, INTER_AREA when shrinking).
enum class PreprocessMode { kPredict, kValidate };

struct DetectorOptions {
  std::vector<std::string> names;  // used when the model has no `names` metadata
  int threads = 0;                 // OpenCV threads; 0 = all cores
};

class Detector {
 public:
  // Throws cad2skill::Error naming the file for a missing or non-ONNX file, a dynamic-axis
  // export, or an output that matches neither contract (with the input and output shapes).
  static Detector Load(const std::filesystem::path& path, const DetectorOptions& options = {});
  static Detector FromModel(OnnxModel model, const DetectorOptions& options = {});

  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  ~Detector();

  ModelTask task() const { return task_; }
  const std::vector<std::string>& names() const { return names_; }
  int num_classes() const { return static_cast<int>(names_.size()); }
  int input_width() const { return input_width_; }
  int input_height() const { return input_height_; }
  int num_anchors() const { return num_anchors_; }
  const std::vector<std::string>& patch_log() const { return patch_log_; }
  const std::string& source() const { return source_; }
  const OnnxModelInfo& info() const { return info_; }

  // The network input for a BGR image: letterboxed, RGB, 0..1, (1, 3, H, W).
  cv::Mat Preprocess(const cv::Mat& bgr, PreprocessMode mode, Letterbox* letterbox) const;
  // The raw (1, C, N) output for a prepared input.
  cv::Mat Forward(const cv::Mat& blob);
  std::vector<Detection> Detect(const cv::Mat& bgr, const DecodeOptions& options = {},
                                PreprocessMode mode = PreprocessMode::kPredict);

 private:
  Detector() = default;
  struct Net;
  std::unique_ptr<Net> net_;
  ModelTask task_ = ModelTask::kObb;
  std::vector<std::string> names_;
  int input_width_ = 0, input_height_ = 0, num_anchors_ = 0;
  std::vector<std::string> patch_log_;
  std::string source_, input_name_;
  OnnxModelInfo info_;
};

// The letterboxed image (pad value 114) for a BGR image; the resize is linear.
cv::Mat LetterboxImage(const cv::Mat& bgr, const Letterbox& letterbox, int input_width,
                       int input_height, int interpolation);

}  // namespace cad2skill::detect
