// Labelled frames for validation: an Ultralytics data.yaml split, or an images folder with its
// labels folder; YOLO-OBB label and prediction files read into boxes in pixels.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "detect/metrics.h"

namespace cad2skill::detect {

struct LabelledImage {
  std::filesystem::path image;
  std::filesystem::path label;  // may not exist: an image without objects
};

struct LabelledSet {
  std::vector<std::string> names;  // empty when the source has none (a labels folder)
  std::vector<LabelledImage> images;
};

// data.yaml as Ultralytics reads it: optional `path` (relative to the file), the split as a
// folder, a .txt list of images or a list of those, `names` as a map or a list; labels beside
// `images/` folders in `labels/`. An empty split reads the names only.
LabelledSet ReadDataYaml(const std::filesystem::path& yaml, const std::string& split);
LabelledSet ReadImageFolder(const std::filesystem::path& images,
                            const std::filesystem::path& labels);

bool IsImageFile(const std::filesystem::path& path);
std::vector<std::filesystem::path> ListImages(const std::filesystem::path& folder);

// An oriented box from four corners, as Ultralytics' xyxyxyxy2xywhr (cv::minAreaRect).
OrientedBox BoxFromCorners(const std::array<Eigen::Vector2d, 4>& corners);

// One label line as written: its class and four corners, normalised.
struct LabelCorners {
  std::array<Eigen::Vector2d, 4> corners;
  int class_id = 0;
};
std::vector<LabelCorners> ReadObbCorners(const std::filesystem::path& path, int num_classes);

// `class x1 y1 x2 y2 x3 y3 x4 y4` per line, normalised; errors name the file and line. With
// confidences (`... conf`, our detect output) the lines become detections.
std::vector<LabelBox> ReadObbLabels(const std::filesystem::path& path, int width, int height,
                                    int num_classes);
// With `confidence_optional`, a line without one (a truth label) is a detection of confidence 1.
std::vector<Detection> ReadObbPredictions(const std::filesystem::path& path, int width, int height,
                                          int num_classes, bool confidence_optional = false);

}  // namespace cad2skill::detect
