// core/image_check.h on files OpenCV writes: every valid variant passes with its size, and the
// same files cut short at any length, or with a header claiming a huge size, are errors.
#include "core/image_check.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class ImageCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cad2skill_image_check_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& bytes) {
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
    return dir_ / name;
  }
  static std::string Encode(const std::string& ext, const cv::Mat& m, std::vector<int> p = {}) {
    std::vector<uchar> b;
    EXPECT_TRUE(cv::imencode(ext, m, b, p));
    return std::string(b.begin(), b.end());
  }
  std::string Message(const fs::path& f) {
    try {
      CheckImageFile(f);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(ImageCheck, ValidFilesPassWithTheirSizeAndCutOnesFailAtEveryLength) {
  cv::Mat img(37, 53, CV_8UC3);
  cv::randu(img, 0, 255);
  cv::Mat depth(37, 53, CV_16UC1, cv::Scalar(1234));
  const std::vector<std::pair<std::string, std::string>> files = {
      {"a.jpg", Encode(".jpg", img)},
      {"progressive.jpg", Encode(".jpg", img, {cv::IMWRITE_JPEG_PROGRESSIVE, 1})},
      {"restarts.jpg", Encode(".jpg", img, {cv::IMWRITE_JPEG_RST_INTERVAL, 1})},
      {"a.png", Encode(".png", img)},
      {"depth.png", Encode(".png", depth)},
  };
  for (const auto& [name, bytes] : files) {
    const fs::path f = Write(name, bytes);
    const ImageFileInfo info = CheckImageFile(f);
    EXPECT_EQ(info.width, 53) << name;
    EXPECT_EQ(info.height, 37) << name;
    // Every proper prefix is refused (the JPEG's last two bytes are its end-of-image marker).
    for (std::size_t n = 1; n < bytes.size(); n += 1 + bytes.size() / 97) {
      const fs::path cut = Write("cut_" + name, bytes.substr(0, n));
      EXPECT_THAT(Message(cut), HasSubstr(cut.string())) << name << " cut at " << n;
      EXPECT_NE(Message(cut), "") << name << " cut at " << n;
    }
    const fs::path last = Write("last_" + name, bytes.substr(0, bytes.size() - 1));
    EXPECT_THAT(Message(last), HasSubstr("cut short")) << name;
  }
  // Other formats are left to the decoder.
  EXPECT_EQ(CheckImageFile(Write("a.bmp", Encode(".bmp", img))).width, 0);
}

TEST_F(ImageCheck, SizesAndEmptyFilesAreChecked) {
  std::string png = Encode(".png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)));
  const unsigned char big[8] = {0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60};  // 60000 x 60000
  png.replace(16, 8, reinterpret_cast<const char*>(big), 8);
  EXPECT_THAT(Message(Write("big.png", png)),
              HasSubstr("big.png: image of 60000 x 60000 pixels is larger than"));
  EXPECT_THAT(Message(Write("empty.jpg", "")), HasSubstr("empty.jpg: image file is empty"));
  EXPECT_THAT(Message(dir_ / "missing.png"), HasSubstr("missing.png: image file not found"));
  std::string jpg = Encode(".jpg", cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(CheckImageFile(Write("small.jpg", jpg)).width, 8);
  EXPECT_THROW(CheckImageFile(dir_ / "small.jpg", 63), Error);  // 64 pixels, a limit of 63
}

}  // namespace
}  // namespace cad2skill
