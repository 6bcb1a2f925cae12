// The detector's two jobs as the CLI runs them: detect on images, folders, globs, videos and
// recordings, writing JSON, Ultralytics-style txt and overlays; and validate on labelled frames,
// writing the metrics table, JSON, the PR curve and the confusion matrix.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace cv {
class VideoCapture;
}

#include "detect/dataset.h"
#include "detect/detector.h"
#include "detect/metrics.h"

namespace cad2skill::detect {

// One input frame: an image file, or frame `index` of a video.
struct Frame {
  std::string name;  // unique output stem
  std::filesystem::path source;
  int index = 0;
  cv::Mat bgr;
};

// Expands SOURCE arguments into a frame reader: an image, a folder of images, a glob
// (`frames/*.png`), a video (mp4, avi, mov, mkv, webm) or a recording folder (its color/).
class FrameSource {
 public:
  explicit FrameSource(const std::vector<std::string>& sources);
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  // The next frame. An image that cannot be read (missing, cut short, too large, undecodable)
  // is skipped with a warning naming it, and listed in skipped().
  bool Next(Frame& frame);
  int total() const { return total_; }  // frames expected (videos by their frame count)
  const std::vector<std::string>& skipped() const { return skipped_; }

 private:
  struct Item {
    std::filesystem::path path;
    bool video = false;
  };
  std::string UniqueName(const std::string& stem);
  std::vector<Item> items_;
  std::size_t next_item_ = 0;
  int total_ = 0, video_frame_ = 0;
  std::unique_ptr<cv::VideoCapture> capture_;
  std::map<std::string, int> used_names_;
  std::vector<std::string> skipped_;
};

std::vector<std::string> ReadNamesFromDataYaml(const std::filesystem::path& yaml);

struct DetectRunOptions {
  std::filesystem::path model;
  std::vector<std::string> sources;
  std::filesystem::path out;
  DecodeOptions decode;            // conf 0.25, IoU 0.7, 300 detections
  std::vector<std::string> names;  // when the model has no names metadata
  bool overlays = true;
  int threads = 0;
};

struct DetectRunSummary {
  int frames = 0;
  int detections = 0;
  std::map<std::string, int> per_class;
  double ms_per_frame = 0;
  std::vector<std::string> skipped;  // why each unreadable image was skipped
};

// Detections of every frame of the sources. Images that cannot be read are skipped and the
// others processed; then, with the outputs written, an Error lists how many were skipped.
DetectRunSummary RunDetect(const DetectRunOptions& options);

// Ultralytics save_txt for OBB: `class x1 y1 x2 y2 x3 y3 x4 y4 conf`, corners normalised.
std::string ObbTextLine(const Detection& d, int width, int height);
void DrawDetections(cv::Mat& bgr, const std::vector<Detection>& detections,
                    const std::vector<std::string>& names);

struct ValidateRunOptions {
  std::filesystem::path model;  // empty with `predictions`
  std::filesystem::path data_yaml;
  std::string split = "val";
  std::filesystem::path images, labels;
  std::filesystem::path predictions;  // saved `class x1..y4 conf` files to score without a model
  std::filesystem::path out;
  std::vector<std::string> names;
  float conf = 0.01f;  // Ultralytics' OBB validation defaults
  double iou = 0.7;
  int max_det = 300;
  bool polygon = false;  // also DOTA-style polygon-IoU metrics
  bool save_predictions = false;
  int threads = 0;
};

struct ValidationReport {
  MetricsSummary metrics;                 // probiou, as Ultralytics
  std::optional<MetricsSummary> polygon;  // with --iou polygon
  std::vector<std::vector<int>> confusion;
  std::vector<std::string> names;
  double ms_per_image = 0;
  std::string table;
  std::string size_table;  // FormatSizeRecallTable of `metrics`
};

ValidationReport RunValidation(const ValidateRunOptions& options);

// The core of `val` without files: runs `detector` with validation preprocessing on every image
// of `set` and scores it (the trainer's per-epoch validation calls this too).
ValidationReport EvaluateDetector(Detector& detector, const LabelledSet& set,
                                  const DecodeOptions& decode, bool polygon = false);

// The table `yolo val` prints: Class, Images, Instances, P, R, mAP50, mAP50-95.
std::string FormatMetricsTable(const MetricsSummary& metrics);

// Recall at IoU 0.5 by label size (the square root of the box's area, px; kSizeEdgesPx), per
// class and over all: "found at the best-F1 confidence / found at any confidence (labels)".
std::string FormatSizeRecallTable(const MetricsSummary& metrics);

}  // namespace cad2skill::detect
