#include "detect/detector.h"

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <thread>

#include "core/error.h"
#include "core/log.h"

namespace cad2skill::detect {

struct Detector::Net {
  cv::dnn::Net net;
};

std::string TaskName(ModelTask task) { return task == ModelTask::kObb ? "obb" : "detect"; }

Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;
Detector::~Detector() = default;

Detector Detector::Load(const std::filesystem::path& path, const DetectorOptions& options) {
  return FromModel(OnnxModel::Load(path), options);
}

Detector Detector::FromModel(OnnxModel model, const DetectorOptions& options) {
  Detector d;
  d.source_ = model.source();
  d.info_ = model.Info();
  const OnnxModelInfo& info = d.info_;
  const std::string shapes = info.Describe();
  if (info.inputs.size() != 1)
    throw Error(d.source_ + ": expected one input 'images' (1, 3, H, W), got " + shapes);
  const TensorInfo& input = info.inputs.front();
  if (!input.IsStatic())
    throw Error(d.source_ + ": the model has dynamic axes (" + shapes +
                "); OpenCV DNN cannot run it. Export with fixed shapes: yolo export "
                "format=onnx opset=12 dynamic=False");
  if (input.shape.size() != 4 || input.shape[0] != 1 || input.shape[1] != 3)
    throw Error(d.source_ + ": input is not a (1, 3, H, W) image tensor: " + shapes);
  d.input_name_ = input.name;
  d.input_height_ = static_cast<int>(input.shape[2]);
  d.input_width_ = static_cast<int>(input.shape[3]);
  if (d.input_width_ % 32 != 0 || d.input_height_ % 32 != 0)
    throw Error(d.source_ + ": input size " + std::to_string(d.input_width_) + "x" +
                std::to_string(d.input_height_) + " is not a multiple of the stride 32: " + shapes);
  for (int s : {8, 16, 32}) d.num_anchors_ += (d.input_width_ / s) * (d.input_height_ / s);
  if (info.outputs.empty()) throw Error(d.source_ + ": the model has no output: " + shapes);
  const TensorInfo& output = info.outputs.front();
  if (output.shape.size() != 3 || (output.IsStatic() && output.shape[0] != 1))
    throw Error(d.source_ + ": output is not (1, 4 + nc [+ 1], N): " + shapes);

  if (const auto it = info.metadata.find("names"); it != info.metadata.end()) {
    d.names_ = ParseNamesMetadata(it->second);
    if (!options.names.empty() && options.names != d.names_)
      log::Warn(
          "{}: model metadata names ({} classes) differ from the given names; using the "
          "model's",
          d.source_, d.names_.size());
  } else {
    d.names_ = options.names;
  }
  std::string task_meta;
  if (const auto it = info.metadata.find("task"); it != info.metadata.end()) task_meta = it->second;
  if (const auto it = info.metadata.find("imgsz"); it != info.metadata.end()) {
    const auto sz = ParseIntList(it->second);
    if (!sz.empty() && (sz.front() != d.input_height_ || sz.back() != d.input_width_))
      log::Warn("{}: metadata imgsz {} differs from the input shape {}", d.source_, it->second,
                input.ShapeString());
  }

  d.patch_log_ = model.PatchForOpenCv();
  for (const auto& line : d.patch_log_) log::Info("{}: {}", d.source_, line);
  const std::string bytes = model.Serialize();
  d.net_ = std::make_unique<Net>();
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  try {
    d.net_->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& e) {
    throw Error(d.source_ + ": OpenCV DNN cannot load the model (" + shapes + "): " + e.what());
  }
  d.net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  d.net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  cv::setNumThreads(options.threads > 0 ? options.threads
                                        : static_cast<int>(std::thread::hardware_concurrency()));

  // The output's channel count; from the declared shape, else from one forward pass.
  std::int64_t channels = output.shape[1], anchors = output.shape[2];
  if (!output.IsStatic()) {
    const cv::Mat out = d.Forward(
        cv::Mat(std::vector<int>{1, 3, d.input_height_, d.input_width_}, CV_32F, cv::Scalar(0)));
    channels = out.size[1];
    anchors = out.size[2];
  }
  if (anchors != d.num_anchors_)
    throw Error(d.source_ + ": output has " + std::to_string(anchors) + " anchors, expected " +
                std::to_string(d.num_anchors_) + " for a " + std::to_string(d.input_width_) + "x" +
                std::to_string(d.input_height_) + " input (strides 8, 16, 32): " + shapes);
  const auto nc = static_cast<std::int64_t>(d.names_.size());
  if (!d.names_.empty()) {
    if (channels == 4 + nc + 1 && task_meta != "detect") {
      d.task_ = ModelTask::kObb;
    } else if (channels == 4 + nc && task_meta != "obb") {
      d.task_ = ModelTask::kDetect;
    } else {
      throw Error(d.source_ + ": class count mismatch: " + std::to_string(nc) +
                  " class names but the output has " + std::to_string(channels) +
                  " channels (OBB needs 4 + nc + 1 = " + std::to_string(4 + nc + 1) +
                  ", detect 4 + nc = " + std::to_string(4 + nc) + "): " + shapes);
    }
  } else {
    d.task_ = task_meta == "detect" ? ModelTask::kDetect : ModelTask::kObb;
    const std::int64_t n = channels - 4 - (d.task_ == ModelTask::kObb ? 1 : 0);
    if (n < 1)
      throw Error(d.source_ + ": output has " + std::to_string(channels) +
                  " channels, too few for any class: " + shapes);
    log::Warn("{}: no class names in the model or given; assuming task {} with {} classes",
              d.source_, TaskName(d.task_), n);
    for (std::int64_t i = 0; i < n; ++i) d.names_.push_back("class" + std::to_string(i));
  }
  return d;
}

cv::Mat LetterboxImage(const cv::Mat& bgr, const Letterbox& l, int input_width, int input_height,
                       int interpolation) {
  cv::Mat resized = bgr;
  if (bgr.cols != l.resized_width || bgr.rows != l.resized_height)
    cv::resize(bgr, resized, cv::Size(l.resized_width, l.resized_height), 0, 0, interpolation);
  cv::Mat out;
  const int right = input_width - l.resized_width - l.pad_left;
  const int bottom = input_height - l.resized_height - l.pad_top;
  cv::copyMakeBorder(resized, out, l.pad_top, bottom, l.pad_left, right, cv::BORDER_CONSTANT,
                     cv::Scalar(114, 114, 114));
  return out;
}

cv::Mat Detector::Preprocess(const cv::Mat& bgr, PreprocessMode mode, Letterbox* letterbox) const {
  if (bgr.empty()) throw Error(source_ + ": empty image given to the detector");
  cv::Mat image = bgr;
  if (image.channels() == 1) cv::cvtColor(bgr, image, cv::COLOR_GRAY2BGR);
  if (image.channels() == 4) cv::cvtColor(bgr, image, cv::COLOR_BGRA2BGR);
  if (image.depth() != CV_8U) throw Error(source_ + ": the detector takes 8-bit images");
  Letterbox l;
  int interpolation = cv::INTER_LINEAR;
  if (mode == PreprocessMode::kPredict) {
    l = Letterbox::Compute(image.cols, image.rows, input_width_, input_height_);
  } else {
    l = Letterbox::ComputeForValidation(image.cols, image.rows, input_width_, input_height_);
    if (std::max(image.cols, image.rows) > std::min(input_width_, input_height_))
      interpolation = cv::INTER_AREA;
  }
  if (letterbox) *letterbox = l;
  const cv::Mat boxed = LetterboxImage(image, l, input_width_, input_height_, interpolation);
  // Ultralytics divides the letterboxed image by 255 (`im /= 255`); blobFromImage's scale
  // multiplies by the rounded reciprocal, which differs in the last bit for most pixel values.
  cv::Mat blob = cv::dnn::blobFromImage(boxed, 1.0, cv::Size(), cv::Scalar(), /*swapRB=*/true,
                                        /*crop=*/false, CV_32F);
  float* v = blob.ptr<float>();
  for (std::size_t i = 0, n = blob.total(); i < n; ++i) v[i] = v[i] / 255.0f;
  return blob;
}

cv::Mat Detector::Forward(const cv::Mat& blob) {
  try {
    net_->net.setInput(blob, input_name_);
    cv::Mat out = net_->net.forward();
    if (out.dims != 3 || out.size[0] != 1)
      throw Error(source_ + ": output is not (1, C, N): " + info_.Describe());
    if (!out.isContinuous()) out = out.clone();
    return out;
  } catch (const cv::Exception& e) {
    throw Error(source_ + ": OpenCV DNN forward failed (" + info_.Describe() + "): " + e.what());
  }
}

std::vector<Detection> Detector::Detect(const cv::Mat& bgr, const DecodeOptions& options,
                                        PreprocessMode mode) {
  Letterbox l;
  const cv::Mat blob = Preprocess(bgr, mode, &l);
  const cv::Mat out = Forward(blob);
  const int channels = out.size[1], n = out.size[2];
  const int expected = 4 + num_classes() + (task_ == ModelTask::kObb ? 1 : 0);
  if (channels != expected || n != num_anchors_)
    throw Error(source_ + ": output (1, " + std::to_string(channels) + ", " + std::to_string(n) +
                ") does not match (1, " + std::to_string(expected) + ", " +
                std::to_string(num_anchors_) + ")");
  const auto* data = out.ptr<float>();
  return task_ == ModelTask::kObb ? DecodeObb(data, num_classes(), n, l, options)
                                  : DecodeAxisAligned(data, num_classes(), n, l, options);
}

}  // namespace cad2skill::detect
