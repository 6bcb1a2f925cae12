#include "train_export/train_data.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image_check.h"

namespace cad2skill::train_export {
namespace fs = std::filesystem;
using Corners = std::array<Eigen::Vector2d, 4>;

TrainDataset::TrainDataset(const detect::LabelledSet& set, int image_size, int num_classes,
                           std::size_t cache_bytes)
    : image_size_(image_size), cache_limit_(cache_bytes) {
  if (image_size <= 0 || image_size % 32 != 0)
    throw UsageError("training image size must be a positive multiple of 32, got " +
                     std::to_string(image_size));
  for (const auto& li : set.images) {
    Item item;
    item.image = li.image;
    for (const auto& l : detect::ReadObbCorners(li.label, num_classes)) {
      item.corners.push_back(l.corners);
      item.classes.push_back(l.class_id);
    }
    items_.push_back(std::move(item));
  }
  if (items_.empty()) throw Error("training set has no images");
  cache_.resize(items_.size());
}

std::size_t TrainDataset::cached_bytes() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_bytes_;
}

void TrainDataset::Preload() const {
  if (cache_limit_ == 0) return;
  std::mutex error_mutex;
  std::exception_ptr error;
  cv::parallel_for_(cv::Range(0, size()), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      {
        std::lock_guard<std::mutex> lock(cache_mutex_);
        if (cache_full_) return;
      }
      try {
        std::vector<Corners> corners;
        LoadResized(i, corners);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        return;
      }
    }
  });
  if (error) std::rethrow_exception(error);
}

int TrainDataset::cached_images() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_count_;
}

int TrainDataset::instances() const {
  int n = 0;
  for (const auto& i : items_) n += static_cast<int>(i.classes.size());
  return n;
}

cv::Mat TrainDataset::LoadResized(int index, std::vector<Corners>& corners) const {
  const Item& item = items_[static_cast<std::size_t>(index)];
  cv::Mat img;
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    img = cache_[static_cast<std::size_t>(index)];  // shared, never written
  }
  if (img.empty()) {
    CheckImageFile(item.image);
    img = cv::imread(item.image.string(), cv::IMREAD_COLOR);
    if (img.empty()) throw Error(item.image.string() + ": cannot decode image");
    const double r = static_cast<double>(image_size_) / std::max(img.cols, img.rows);
    if (r != 1.0) {
      const int w = std::min(static_cast<int>(std::ceil(img.cols * r)), image_size_);
      const int h = std::min(static_cast<int>(std::ceil(img.rows * r)), image_size_);
      cv::resize(img, img, {w, h}, 0, 0, r > 1 ? cv::INTER_LINEAR : cv::INTER_AREA);
    }
    const std::size_t bytes = img.total() * img.elemSize();
    std::lock_guard<std::mutex> lock(cache_mutex_);
    cv::Mat& slot = cache_[static_cast<std::size_t>(index)];
    if (slot.empty() && cache_bytes_ + bytes <= cache_limit_) {
      slot = img;
      cache_bytes_ += bytes;
      ++cache_count_;
    } else if (slot.empty()) {
      cache_full_ = true;
    }
  }
  corners = item.corners;
  for (auto& k : corners)
    for (auto& p : k) p = {p.x() * img.cols, p.y() * img.rows};
  return img;
}

std::vector<detect::LabelBox> TransformBoxes(const std::vector<Corners>& corners,
                                             const std::vector<int>& classes, const cv::Mat& m,
                                             double area_scale, int width, int height) {
  std::vector<detect::LabelBox> out;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    Corners t;
    for (int k = 0; k < 4; ++k) {
      const auto& p = corners[i][static_cast<std::size_t>(k)];
      t[static_cast<std::size_t>(k)] = {
          m.at<double>(0, 0) * p.x() + m.at<double>(0, 1) * p.y() + m.at<double>(0, 2),
          m.at<double>(1, 0) * p.x() + m.at<double>(1, 1) * p.y() + m.at<double>(1, 2)};
    }
    const OrientedBox before = detect::BoxFromCorners(corners[i]);
    const OrientedBox b = detect::BoxFromCorners(t);
    if (b.width < 2 || b.height < 2) continue;
    if (b.Area() < 0.1 * before.Area() * area_scale) continue;
    if (b.center.x() < 0 || b.center.y() < 0 || b.center.x() >= width || b.center.y() >= height)
      continue;
    out.push_back({b, classes[i]});
  }
  return out;
}

namespace {

void AugmentHsv(cv::Mat& img, const AugmentOptions& o, Rng& rng) {
  if (o.hsv_h == 0 && o.hsv_s == 0 && o.hsv_v == 0) return;
  const double rh = rng.Uniform(-1, 1) * o.hsv_h + 1, rs = rng.Uniform(-1, 1) * o.hsv_s + 1,
               rv = rng.Uniform(-1, 1) * o.hsv_v + 1;
  cv::Mat hsv;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
  cv::Mat lut(1, 256, CV_8UC3);
  for (int x = 0; x < 256; ++x) {
    lut.at<cv::Vec3b>(0, x) = {static_cast<uchar>(static_cast<int>(x * rh) % 180),
                               cv::saturate_cast<uchar>(x * rs), cv::saturate_cast<uchar>(x * rv)};
  }
  cv::LUT(hsv, lut, hsv);
  cv::cvtColor(hsv, img, cv::COLOR_HSV2BGR);
}

}  // namespace

TrainSample TrainDataset::Load(int index, bool augment, bool mosaic, const AugmentOptions& o,
                               Rng& rng) const {
  const int S = image_size_;
  cv::Mat canvas;
  std::vector<Corners> corners;
  std::vector<int> classes;
  int border = 0;  // Ultralytics' mosaic_border: the affine step crops the 2S canvas to S
  if (augment && mosaic && rng.Uniform() < o.mosaic) {
    canvas = cv::Mat(2 * S, 2 * S, CV_8UC3, cv::Scalar(114, 114, 114));
    const int xc = static_cast<int>(rng.Uniform(0.5 * S, 1.5 * S));
    const int yc = static_cast<int>(rng.Uniform(0.5 * S, 1.5 * S));
    int indices[4] = {index, 0, 0, 0};
    for (int k = 1; k < 4; ++k) indices[k] = static_cast<int>(rng.UniformInt(0, size() - 1));
    for (int k = 0; k < 4; ++k) {
      std::vector<Corners> c;
      const cv::Mat img = LoadResized(indices[k], c);
      const int w = img.cols, h = img.rows;
      int x1a, y1a, x2a, y2a, x1b, y1b, x2b, y2b;
      if (k == 0) {
        x1a = std::max(xc - w, 0), y1a = std::max(yc - h, 0), x2a = xc, y2a = yc;
        x1b = w - (x2a - x1a), y1b = h - (y2a - y1a), x2b = w, y2b = h;
      } else if (k == 1) {
        x1a = xc, y1a = std::max(yc - h, 0), x2a = std::min(xc + w, 2 * S), y2a = yc;
        x1b = 0, y1b = h - (y2a - y1a), x2b = std::min(w, x2a - x1a), y2b = h;
      } else if (k == 2) {
        x1a = std::max(xc - w, 0), y1a = yc, x2a = xc, y2a = std::min(2 * S, yc + h);
        x1b = w - (x2a - x1a), y1b = 0, x2b = w, y2b = std::min(y2a - y1a, h);
      } else {
        x1a = xc, y1a = yc, x2a = std::min(xc + w, 2 * S), y2a = std::min(2 * S, yc + h);
        x1b = 0, y1b = 0, x2b = std::min(w, x2a - x1a), y2b = std::min(y2a - y1a, h);
      }
      img(cv::Rect(x1b, y1b, x2b - x1b, y2b - y1b))
          .copyTo(canvas(cv::Rect(x1a, y1a, x2a - x1a, y2a - y1a)));
      const double padw = x1a - x1b, padh = y1a - y1b;
      const Item& item = items_[static_cast<std::size_t>(indices[k])];
      for (std::size_t i = 0; i < c.size(); ++i) {
        for (auto& p : c[i]) p += Eigen::Vector2d(padw, padh);
        corners.push_back(c[i]);
        classes.push_back(item.classes[i]);
      }
    }
    border = -S / 2;
  } else {
    std::vector<Corners> c;
    const cv::Mat img = LoadResized(index, c);
    const auto l = detect::Letterbox::Compute(img.cols, img.rows, S, S);
    canvas = detect::LetterboxImage(img, l, S, S, cv::INTER_LINEAR);
    for (auto& k : c)
      for (auto& p : k) p = l.ToInput(p);
    corners = c;
    classes = items_[static_cast<std::size_t>(index)].classes;
  }
  TrainSample s;
  if (!augment) {
    s.image = canvas;
    s.boxes = TransformBoxes(corners, classes, cv::Mat::eye(2, 3, CV_64F), 1.0, S, S);
    return s;
  }
  // Random affine (Ultralytics' random_perspective without shear and perspective).
  const int out_w = canvas.cols + 2 * border, out_h = canvas.rows + 2 * border;
  cv::Mat C = cv::Mat::eye(3, 3, CV_64F);
  C.at<double>(0, 2) = -canvas.cols / 2.0;
  C.at<double>(1, 2) = -canvas.rows / 2.0;
  const double angle = rng.Uniform(-o.degrees, o.degrees);
  const double scale = rng.Uniform(1 - o.scale, 1 + o.scale);
  cv::Mat R = cv::Mat::eye(3, 3, CV_64F);
  cv::getRotationMatrix2D({0, 0}, angle, scale).copyTo(R.rowRange(0, 2));
  cv::Mat T = cv::Mat::eye(3, 3, CV_64F);
  T.at<double>(0, 2) = rng.Uniform(0.5 - o.translate, 0.5 + o.translate) * out_w;
  T.at<double>(1, 2) = rng.Uniform(0.5 - o.translate, 0.5 + o.translate) * out_h;
  cv::Mat M = T * R * C;
  // Flips folded into the same matrix.
  if (rng.Uniform() < o.fliplr) {
    cv::Mat Fx = (cv::Mat_<double>(3, 3) << -1, 0, out_w, 0, 1, 0, 0, 0, 1);
    M = Fx * M;
  }
  if (rng.Uniform() < o.flipud) {
    cv::Mat Fy = (cv::Mat_<double>(3, 3) << 1, 0, 0, 0, -1, out_h, 0, 0, 1);
    M = Fy * M;
  }
  const cv::Mat M2 = M.rowRange(0, 2).clone();
  cv::warpAffine(canvas, s.image, M2, {out_w, out_h}, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar(114, 114, 114));
  AugmentHsv(s.image, o, rng);
  s.boxes = TransformBoxes(corners, classes, M2, scale * scale, out_w, out_h);
  return s;
}

Batch MakeBatch(const std::vector<TrainSample>& samples) {
  Batch b;
  b.size = static_cast<int>(samples.size());
  if (samples.empty()) return b;
  const int S = samples[0].image.rows;
  b.images.resize(static_cast<std::size_t>(b.size) * 3 * S * S);
  for (int i = 0; i < b.size; ++i) {
    const cv::Mat& img = samples[static_cast<std::size_t>(i)].image;
    float* dst = b.images.data() + static_cast<std::size_t>(i) * 3 * S * S;
    // BGR 8-bit -> planar RGB in 0..1: one vectorised conversion, split into the batch's planes.
    cv::Mat scaled;
    img.convertTo(scaled, CV_32FC3);
    std::vector<cv::Mat> planes;
    for (int c = 2; c >= 0; --c)
      planes.emplace_back(S, S, CV_32F, dst + static_cast<std::size_t>(c) * S * S);
    cv::split(scaled, planes);
    // Divided by 255 as Ultralytics and the detector do (not multiplied by its reciprocal).
    for (std::size_t k = 0, n = 3u * static_cast<std::size_t>(S) * S; k < n; ++k)
      dst[k] = dst[k] / 255.0f;
    for (const auto& l : samples[static_cast<std::size_t>(i)].boxes) {
      const OrientedBox r = detect::Regularize(l.box);
      b.targets.push_back({static_cast<float>(i), static_cast<float>(l.class_id),
                           static_cast<float>(r.center.x()), static_cast<float>(r.center.y()),
                           static_cast<float>(r.width), static_cast<float>(r.height),
                           static_cast<float>(r.angle_rad)});
    }
  }
  return b;
}

BatchLoader::BatchLoader(const TrainDataset& data, int batch_size, std::uint64_t seed, int epoch,
                         bool augment, bool mosaic, const AugmentOptions& options)
    : data_(data),
      batch_size_(batch_size),
      seed_(seed),
      epoch_(epoch),
      augment_(augment),
      mosaic_(mosaic),
      options_(options) {
  order_.resize(static_cast<std::size_t>(data.size()));
  for (int i = 0; i < data.size(); ++i) order_[static_cast<std::size_t>(i)] = i;
  if (augment) {
    Rng rng(DeriveSeed(seed, RngStream::kTrain, {static_cast<std::uint64_t>(epoch)}));
    for (std::size_t i = order_.size(); i > 1; --i)
      std::swap(
          order_[i - 1],
          order_[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
  }
  num_batches_ = (data.size() + batch_size - 1) / batch_size;
  thread_ = std::thread([this] { Run(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void BatchLoader::Run() {
  try {
    for (int b = 0; b < num_batches_; ++b) {
      std::vector<TrainSample> samples;
      for (int k = b * batch_size_; k < std::min((b + 1) * batch_size_, data_.size()); ++k) {
        const int index = order_[static_cast<std::size_t>(k)];
        Rng rng(
            DeriveSeed(seed_, RngStream::kTrain,
                       {static_cast<std::uint64_t>(epoch_), static_cast<std::uint64_t>(index), 1}));
        samples.push_back(data_.Load(index, augment_, mosaic_, options_, rng));
      }
      Batch batch = MakeBatch(samples);
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || queue_.size() < 2; });
      if (stop_) return;
      queue_.push_back(std::move(batch));
      cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = true;
  cv_.notify_all();
}

bool BatchLoader::Next(Batch& batch) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return !queue_.empty() || done_; });
  if (!queue_.empty()) {
    batch = std::move(queue_.front());
    queue_.pop_front();
    cv_.notify_all();
    return true;
  }
  if (error_) std::rethrow_exception(error_);
  return false;
}

}  // namespace cad2skill::train_export
