// Training batches from an Ultralytics OBB dataset: images letterboxed (or mosaicked) to the
// training size, augmented with the oriented boxes kept right (HSV jitter, flips, random affine
// with the corners transformed and re-fitted), prepared on a background thread.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "core/rng.h"
#include "detect/dataset.h"
#include "detect/detector.h"

namespace cad2skill::train_export {

struct AugmentOptions {
  double hsv_h = 0.015, hsv_s = 0.7, hsv_v = 0.4;  // Ultralytics' defaults
  double degrees = 0.0, translate = 0.1, scale = 0.5;
  double fliplr = 0.5, flipud = 0.0;
  double mosaic = 1.0;  // probability
};

struct TrainSample {
  cv::Mat image;                        // S x S, BGR 8-bit
  std::vector<detect::LabelBox> boxes;  // pixels of `image`
};

class TrainDataset {
 public:
  // Reads every label file once; errors name the file and line. Each image is decoded and
  // resized once and kept in memory while the cache holds less than `cache_bytes` (0: no
  // cache); beyond it, images are read from disk every time.
  TrainDataset(const detect::LabelledSet& set, int image_size, int num_classes,
               std::size_t cache_bytes = 0);
  int size() const { return static_cast<int>(items_.size()); }
  int image_size() const { return image_size_; }
  // Sample `index`, augmented when `augment`; random draws come from `rng` only.
  TrainSample Load(int index, bool augment, bool mosaic, const AugmentOptions& options,
                   Rng& rng) const;
  int instances() const;
  // Decodes the images into the cache on all cores, until the cache is full.
  void Preload() const;
  // Bytes of decoded images held in memory now, and how many images.
  std::size_t cached_bytes() const;
  int cached_images() const;

 private:
  struct Item {
    std::filesystem::path image;
    std::vector<std::array<Eigen::Vector2d, 4>> corners;  // normalised
    std::vector<int> classes;
  };
  // The image with its long side resized to S, and its boxes' corners in its pixels.
  cv::Mat LoadResized(int index, std::vector<std::array<Eigen::Vector2d, 4>>& corners) const;
  std::vector<Item> items_;
  int image_size_;
  std::size_t cache_limit_;
  mutable std::mutex cache_mutex_;
  mutable std::vector<cv::Mat> cache_;  // the resized images, empty where not cached
  mutable std::size_t cache_bytes_ = 0;
  mutable int cache_count_ = 0;
  mutable bool cache_full_ = false;  // an image was refused for lack of room
};

// Corners transformed by a 2x3 affine matrix, re-fitted as oriented boxes; boxes that shrink
// below 2 px or lose 90% of their (scaled) area, or whose centre leaves the image, are dropped.
std::vector<detect::LabelBox> TransformBoxes(
    const std::vector<std::array<Eigen::Vector2d, 4>>& corners, const std::vector<int>& classes,
    const cv::Mat& affine, double area_scale, int width, int height);

struct Batch {
  int size = 0;
  std::vector<float> images;                  // (B, 3, S, S) RGB in 0..1
  std::vector<std::array<float, 7>> targets;  // [image, class, cx, cy, w, h, angle], pixels
};

// Prepares the batches of one epoch on a background thread (a bounded queue of two). The order
// is a permutation from (seed, epoch); each sample's augmentation from (seed, epoch, index), so
// the batches are the same however the thread is scheduled.
class BatchLoader {
 public:
  BatchLoader(const TrainDataset& data, int batch_size, std::uint64_t seed, int epoch, bool augment,
              bool mosaic, const AugmentOptions& options);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;
  int num_batches() const { return num_batches_; }
  bool Next(Batch& batch);  // false after the last batch

 private:
  void Run();
  const TrainDataset& data_;
  int batch_size_, num_batches_;
  std::uint64_t seed_;
  int epoch_;
  bool augment_, mosaic_;
  AugmentOptions options_;
  std::vector<int> order_;
  std::deque<Batch> queue_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false, done_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

Batch MakeBatch(const std::vector<TrainSample>& samples);

}  // namespace cad2skill::train_export
