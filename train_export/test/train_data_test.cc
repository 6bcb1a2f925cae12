#include "train_export/train_data.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/support/oriented_boxes.h"

namespace cad2skill::train_export {
namespace {

namespace fs = std::filesystem;

std::array<Eigen::Vector2d, 4> Corners(double cx, double cy, double w, double h, double a) {
  return cad2skill::testing::Obb(cx, cy, w, h, a).Corners();
}

TEST(TransformBoxes, AffineMovesAndRefitsCorners) {
  // Rotate 90 degrees about (50, 50) and scale by 2: a 20 x 10 box at (60, 50) lands at
  // (50, 70) with size 40 x 20 and its long side vertical.
  cv::Mat m = cv::getRotationMatrix2D({50, 50}, -90, 2.0);  // OpenCV: positive is counter-clockwise
  const auto out = TransformBoxes({Corners(60, 50, 20, 10, 0)}, {3}, m, 4.0, 200, 200);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].class_id, 3);
  EXPECT_NEAR(out[0].box.center.x(), 50, 1e-3);
  EXPECT_NEAR(out[0].box.center.y(), 70, 1e-3);
  EXPECT_NEAR(std::max(out[0].box.width, out[0].box.height), 40, 1e-3);
  EXPECT_NEAR(std::min(out[0].box.width, out[0].box.height), 20, 1e-3);
  const auto& r = detect::Regularize(out[0].box);
  EXPECT_NEAR(std::abs(std::cos(r.angle_rad)), 0.0, 1e-4);
  // A box pushed off the image, or shrunk to under 2 px, is dropped.
  cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 500, 0, 1, 0);
  EXPECT_TRUE(TransformBoxes({Corners(60, 50, 20, 10, 0)}, {0}, shift, 1.0, 200, 200).empty());
  cv::Mat tiny = (cv::Mat_<double>(2, 3) << 0.05, 0, 0, 0, 0.05, 0);
  EXPECT_TRUE(TransformBoxes({Corners(60, 50, 20, 10, 0)}, {0}, tiny, 1.0, 200, 200).empty());
}

TEST(TrainDataset, FlipAndLetterboxKeepBoxesOnTheirPixels) {
  const fs::path dir =
      fs::temp_directory_path() / ("cad2skill_train_data_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "labels");
  // 128 x 64 image, a white rotated box; the label is its corners.
  cv::Mat img(64, 128, CV_8UC3, cv::Scalar(0, 0, 0));
  const auto c = Corners(40, 30, 30, 12, 0.5);
  std::vector<cv::Point> pts;
  std::ofstream label(dir / "labels/a.txt");
  label << 0;
  for (const auto& p : c) {
    pts.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    label << " " << p.x() / 128 << " " << p.y() / 64;
  }
  label << "\n";
  label.close();
  cv::fillConvexPoly(img, pts, cv::Scalar(255, 255, 255));
  cv::imwrite((dir / "images/a.png").string(), img);
  const auto set = detect::ReadImageFolder(dir / "images", dir / "labels");
  TrainDataset data(set, 64, 1);
  AugmentOptions none;
  none.hsv_h = none.hsv_s = none.hsv_v = 0;
  none.scale = none.translate = 0;
  none.fliplr = 1.0;  // always flip
  Rng rng(1);
  for (bool augment : {false, true}) {
    const TrainSample s = data.Load(0, augment, false, none, rng);
    ASSERT_EQ(s.image.rows, 64);
    ASSERT_EQ(s.boxes.size(), 1u);
    // Letterbox: scale 0.5, 16 px padding above; flipped: x -> 64 - x.
    const double x = augment ? 64 - 20 : 20;
    EXPECT_NEAR(s.boxes[0].box.center.x(), x, 1e-3);
    EXPECT_NEAR(s.boxes[0].box.center.y(), 16 + 15, 1e-3);
    EXPECT_NEAR(s.boxes[0].box.Area(), 15 * 6, 1e-2);
    // The box's centre pixel is white in the image: pixels and labels moved together.
    const auto px = s.image.at<cv::Vec3b>(31, static_cast<int>(x));
    EXPECT_GT(px[0], 200);
  }
  // Batches: RGB in 0..1, targets [image, class, cx, cy, w, h, angle] with w >= h.
  const Batch b = MakeBatch({data.Load(0, false, false, none, rng)});
  ASSERT_EQ(b.targets.size(), 1u);
  EXPECT_GE(b.targets[0][4], b.targets[0][5]);
  EXPECT_NEAR(b.images[0 * 64 * 64 + 0], 114.0f / 255.0f, 1e-6);
  // The loader gives every batch once, deterministically.
  BatchLoader a(data, 1, 7, 0, true, false, none), bl(data, 1, 7, 0, true, false, none);
  Batch x1, x2;
  ASSERT_TRUE(a.Next(x1));
  ASSERT_TRUE(bl.Next(x2));
  EXPECT_EQ(x1.images, x2.images);
  EXPECT_FALSE(a.Next(x1));
  // The in-memory cache: the same batches as from disk, each image decoded once; a cache too
  // small for one image holds none; the image file gone after caching is not read again.
  TrainDataset cached(set, 64, 1, 1 << 20), tiny(set, 64, 1, 100);
  cached.Preload();
  tiny.Preload();
  EXPECT_EQ(cached.cached_images(), 1);
  EXPECT_EQ(cached.cached_bytes(), 64u * 32u * 3u);
  EXPECT_EQ(tiny.cached_images(), 0);
  // Each batch's pixels: planar RGB, the red plane first.
  const Batch from_cache = MakeBatch({cached.Load(0, false, false, none, rng)});
  EXPECT_EQ(from_cache.images, MakeBatch({data.Load(0, false, false, none, rng)}).images);
  const TrainSample plain = data.Load(0, false, false, none, rng);
  const auto bgr = plain.image.at<cv::Vec3b>(31, 20);
  EXPECT_FLOAT_EQ(from_cache.images[static_cast<std::size_t>(31 * 64 + 20)], bgr[2] / 255.0f);
  EXPECT_FLOAT_EQ(from_cache.images[static_cast<std::size_t>(2 * 64 * 64 + 31 * 64 + 20)],
                  bgr[0] / 255.0f);
  fs::remove(dir / "images/a.png");
  EXPECT_NO_THROW(cached.Load(0, true, false, none, rng));
  EXPECT_THROW(tiny.Load(0, false, false, none, rng), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cad2skill::train_export
