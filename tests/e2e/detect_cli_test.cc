// `cad2skill detect` and `cad2skill val` as a user runs them, on a model with a known output and
// images whose labels are the boxes that model finds.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/io.h"
#include "core/oriented_box.h"
#include "detect/onnx_builder.h"
#include "tests/support/cli_runner.h"
#include "tests/support/onnx_models.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCli;

class DetectCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cad2skill_detect_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // 64x64 model, 2 classes. In a 128x96 image (scale 0.5, padding 8 above) it finds a
    // "cuboid" box centred (40, 44), 48 x 20 px at 0.4 rad, and a "star" (96, 60), 16 x 12.
    constexpr int kSize = 64, kC = 7;
    const int n = detect::NumAnchors(kSize);
    std::vector<float> v(static_cast<std::size_t>(kC * n), 0.0f);
    const auto set = [&](int a, std::array<float, kC> row) {
      for (int r = 0; r < kC; ++r)
        v[static_cast<std::size_t>(r * n + a)] = row[static_cast<std::size_t>(r)];
    };
    set(10, {20, 30, 24, 10, 0.9f, 0.0f, 0.4f});
    set(11, {48, 38, 8, 6, 0.0f, 0.7f, 0.0f});
    std::ofstream(dir_ / "model.onnx", std::ios::binary)
        << testing::ConstantOutputModel(kSize, kC, v, "{0: 'cuboid', 1: 'star'}");
    // Images and their labels (the same two boxes, as corners normalised by 128 x 96).
    fs::create_directories(dir_ / "ds/images/val");
    fs::create_directories(dir_ / "ds/labels/val");
    for (int i = 0; i < 3; ++i) {
      cv::Mat img(96, 128, CV_8UC3, cv::Scalar(40 * i, 80, 120));
      cv::imwrite((dir_ / "ds/images/val" / ("img" + std::to_string(i) + ".png")).string(), img);
      std::ofstream(dir_ / "ds/labels/val" / ("img" + std::to_string(i) + ".txt"))
          << Line(0, 40, 44, 48, 20, 0.4) << Line(1, 96, 60, 16, 12, 0.0);
    }
    std::ofstream(dir_ / "ds/data.yaml")
        << "path: .\nval: images/val\nnames:\n  0: cuboid\n  1: star\n";
  }
  void TearDown() override {
    if (!std::getenv("CAD2SKILL_KEEP_TEST_OUTPUT")) fs::remove_all(dir_);
  }

  static std::string Line(int c, double cx, double cy, double w, double h, double angle) {
    OrientedBox b;
    b.center = {cx, cy};
    b.width = w;
    b.height = h;
    b.angle_rad = angle;
    std::string s = std::to_string(c);
    for (const auto& p : b.Corners())
      s += " " + std::to_string(p.x() / 128) + " " + std::to_string(p.y() / 96);
    return s + "\n";
  }
  std::string P(const std::string& rel) const { return (dir_ / rel).string(); }
  fs::path dir_;
};

TEST_F(DetectCli, DetectWritesJsonTxtAndOverlaysForImagesFoldersGlobsAndVideos) {
  // A short video and a recording folder beside the image folder.
  {
    cv::VideoWriter w(P("clip.avi"), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30, {128, 96});
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 3; ++i) w.write(cv::Mat(96, 128, CV_8UC3, cv::Scalar(10, 20, 30 * i)));
  }
  fs::create_directories(dir_ / "rec/color");
  fs::copy_file(dir_ / "ds/images/val/img0.png", dir_ / "rec/color/000000.png");
  const auto r = RunCli(dir_, "detect --model " + P("model.onnx") + " " + P("ds/images/val") +
                                  " '" + P("ds/images/val/img1.*") + "' " + P("clip.avi") + " " +
                                  P("rec") + " --out " + P("det"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("8 frame(s), 16 detection(s)"));
  const auto j = nlohmann::json::parse(ReadFile(dir_ / "det/json/img0.json"));
  ASSERT_EQ(j["detections"].size(), 2u);
  EXPECT_EQ(j["detections"][0]["class"], "cuboid");
  EXPECT_NEAR(j["detections"][0]["center"][0].get<double>(), 40, 1e-3);
  EXPECT_NEAR(j["detections"][0]["center"][1].get<double>(), 44, 1e-3);
  EXPECT_NEAR(j["detections"][0]["size"][0].get<double>(), 48, 1e-3);
  EXPECT_NEAR(j["detections"][0]["angle_rad"].get<double>(), 0.4, 1e-6);
  EXPECT_EQ(j["detections"][1]["class"], "star");
  // The second glob match of img1 gets its own name; video frames are numbered.
  EXPECT_TRUE(fs::exists(dir_ / "det/labels/img1_1.txt"));
  EXPECT_TRUE(fs::exists(dir_ / "det/json/clip_000002.json"));
  EXPECT_TRUE(fs::exists(dir_ / "det/json/000000.json"));
  EXPECT_TRUE(fs::exists(dir_ / "det/overlays/img0.jpg"));
  EXPECT_TRUE(fs::exists(dir_ / "det/overlays/clip.avi"));
  cv::VideoCapture cap(P("det/overlays/clip.avi"));
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)), 3);
  // txt lines: class, four normalised corners, confidence.
  const std::string txt = ReadFile(dir_ / "det/labels/img0.txt");
  std::istringstream first(txt.substr(0, txt.find('\n')));
  std::vector<double> f;
  for (double x; first >> x;) f.push_back(x);
  ASSERT_EQ(f.size(), 10u);
  EXPECT_EQ(f[0], 0);
  EXPECT_NEAR(f[9], 0.9, 1e-6);
}

TEST_F(DetectCli, ValOnDataYamlAndOnSavedPredictionsAgree) {
  const auto r = RunCli(dir_, "val --model " + P("model.onnx") + " --data " + P("ds/data.yaml") +
                                  " --out " + P("val") + " --iou polygon --save-predictions");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("Class     Images  Instances          P          R      mAP50   mAP50-95"));
  // Every label found exactly: P = R = 1, AP 0.995 at every threshold (Ultralytics' ceiling).
  EXPECT_THAT(r.out,
              HasSubstr("all          3          6          1          1      0.995      0.995"));
  EXPECT_THAT(r.out, HasSubstr("cuboid          3          3"));
  EXPECT_THAT(r.out, HasSubstr("polygon IoU:"));
  for (const char* f :
       {"metrics.json", "PR_curve.png", "PR_curve_polygon.png", "confusion_matrix.png"})
    EXPECT_TRUE(fs::exists(dir_ / "val" / f)) << f;
  const auto j = nlohmann::json::parse(ReadFile(dir_ / "val/metrics.json"));
  EXPECT_NEAR(j["metrics"]["map50_95"].get<double>(), 0.995, 1e-9);
  EXPECT_NEAR(j["polygon_iou_metrics"]["map50"].get<double>(), 0.995, 1e-9);
  EXPECT_EQ(j["confusion_matrix"][0][0], 3);
  EXPECT_EQ(j["confusion_matrix"][1][1], 3);
  // Scoring the saved predictions without a model gives the same table.
  const auto p = RunCli(dir_, "val --predictions " + P("val/predictions") + " --images " +
                                  P("ds/images/val") + " --labels " + P("ds/labels/val") +
                                  " --names cuboid,star --out " + P("val2"));
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_THAT(p.out,
              HasSubstr("all          3          6          1          1      0.995      0.995"));
}

TEST_F(DetectCli, BadInputGetsClearErrors) {
  auto r = RunCli(
      dir_, "detect --model " + P("missing.onnx") + " " + P("ds/images/val") + " --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("model file not found"));
  std::ofstream(dir_ / "bad.onnx") << "not a model";
  r = RunCli(dir_,
             "detect --model " + P("bad.onnx") + " " + P("ds/images/val") + " --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("not an ONNX model"));
  r = RunCli(dir_, "val --model " + P("model.onnx") + " --data " + P("ds/data.yaml") +
                       " --names a,b,c --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("class count mismatch"));
  std::ofstream(dir_ / "ds/labels/val/img2.txt") << "0 0.1 0.1 0.2 0.1 0.2 nan 0.1 0.2\n";
  r = RunCli(
      dir_, "val --model " + P("model.onnx") + " --data " + P("ds/data.yaml") + " --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("img2.txt:1"));
  std::ofstream(dir_ / "ds/labels/val/img2.txt") << "0 0.1 0.1 0.2 0.1 0.2 1e30 0.1 0.2\n";
  r = RunCli(
      dir_, "val --model " + P("model.onnx") + " --data " + P("ds/data.yaml") + " --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("img2.txt:1: corner coordinate 1e+30 is not normalised"));
  r = RunCli(dir_,
             "detect --model " + P("model.onnx") + " " + P("nothing_here") + " --out " + P("x"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("source not found"));
}

// A cut JPEG in a folder was decoded by libjpeg with only "Premature end of JPEG file" on stderr
// (exit 0), and an image too large for OpenCV stopped the whole folder: now each bad image is
// skipped with a warning naming it, the others are done, and the run ends with an error.
TEST_F(DetectCli, BadImagesInAFolderAreSkippedNamedAndTheRunFails) {
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", cv::Mat(96, 128, CV_8UC3, cv::Scalar(10, 200, 30)), jpeg);
  fs::create_directories(dir_ / "mixed");
  fs::copy_file(dir_ / "ds/images/val/img0.png", dir_ / "mixed/good.png");
  std::ofstream(dir_ / "mixed/cut.jpg", std::ios::binary)
      .write(reinterpret_cast<const char*>(jpeg.data()),
             static_cast<std::streamsize>(jpeg.size() / 2));
  // A PNG whose header says 60000 x 60000.
  std::string png = ReadFile(dir_ / "ds/images/val/img1.png");
  const unsigned char big[8] = {0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60};
  png.replace(16, 8, reinterpret_cast<const char*>(big), 8);
  std::ofstream(dir_ / "mixed/huge.png", std::ios::binary) << png;
  const auto r =
      RunCli(dir_, "detect --model " + P("model.onnx") + " " + P("mixed") + " --out " + P("det"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(P("mixed/cut.jpg") + ": JPEG file is cut short"));
  EXPECT_THAT(r.err, HasSubstr(P("mixed/huge.png") + ": image of 60000 x 60000 pixels is larger"));
  EXPECT_THAT(r.err, HasSubstr("2 image(s) could not be read and were skipped"));
  EXPECT_TRUE(fs::exists(dir_ / "det/json/good.json"));
  EXPECT_FALSE(fs::exists(dir_ / "det/json/cut.json"));
  const auto summary = nlohmann::json::parse(ReadFile(dir_ / "det/summary.json"));
  EXPECT_EQ(summary["frames"], 1);
  EXPECT_EQ(summary["skipped"].size(), 2u);
}

}  // namespace
}  // namespace cad2skill
