#include "render/image_io.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill::render {
namespace {

float SrgbOetf(float v) {
  v = std::clamp(v, 0.f, 1.f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
}

// Three float channels to an 8-bit BGR image, each value mapped to [0, 1] by `to_unit`.
template <typename Fn>
cv::Mat ToBgr8(const Image<float>& rgb, Fn&& to_unit) {
  cv::Mat m(rgb.height(), rgb.width(), CV_8UC3);
  for (int y = 0; y < rgb.height(); ++y) {
    auto* row = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < rgb.width(); ++x) {
      for (int c = 0; c < 3; ++c) {
        row[3 * x + (2 - c)] =
            static_cast<std::uint8_t>(std::lround(255.f * to_unit(rgb.at(x, y, c))));
      }
    }
  }
  return m;
}

void Encode(const cv::Mat& m, const std::filesystem::path& file, std::vector<int> params = {}) {
  std::vector<uchar> bytes;
  std::string ext = file.extension().string();
  if (!cv::imencode(ext, m, bytes, params)) {
    throw Error(fmt::format("{}: cannot encode image as '{}'", file.string(), ext));
  }
  WriteFileAtomic(file,
                  std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

cv::Mat Decode(const std::filesystem::path& file, int flags) {
  const std::string bytes = ReadFile(file);
  const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
  cv::Mat m = cv::imdecode(buf, flags);
  if (m.empty()) throw Error(fmt::format("{}: cannot decode image", file.string()));
  return m;
}

}  // namespace

float DisplayValue(float x) {
  x = std::max(0.f, x);
  const float mapped = (x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f);
  return SrgbOetf(mapped);
}

namespace {

// The formula DisplayByte stands for.
std::uint8_t DisplayByteOf(float x) {
  return static_cast<std::uint8_t>(std::lround(255.f * std::clamp(DisplayValue(x), 0.f, 1.f)));
}

constexpr float kDisplaySaturated = 1e6f;  // DisplayValue > 1 long before; overflows near 1e19
constexpr std::uint32_t kNearStep = 512;   // floats around a threshold where the formula decides

// thresholds[b - 1]: the least non-negative float whose byte is b or more (b = 1..255). The
// bit patterns of non-negative floats are ordered as the floats, so bisection over them finds
// the exact float where the byte steps up.
const std::array<float, 255>& DisplayThresholds() {
  static const std::array<float, 255> thresholds = [] {
    std::array<float, 255> t{};
    const auto bits = [](float f) { return std::bit_cast<std::uint32_t>(f); };
    const auto value = [](std::uint32_t u) { return std::bit_cast<float>(u); };
    for (int b = 1; b <= 255; ++b) {
      std::uint32_t lo = 0, hi = bits(kDisplaySaturated);  // byte(lo) < b <= byte(hi)
      if (DisplayByteOf(value(hi)) < b) {
        t[static_cast<std::size_t>(b - 1)] = kDisplaySaturated;
        continue;
      }
      while (hi - lo > 1) {
        const std::uint32_t mid = lo + (hi - lo) / 2;
        (DisplayByteOf(value(mid)) >= b ? hi : lo) = mid;
      }
      t[static_cast<std::size_t>(b - 1)] = value(hi);
    }
    return t;
  }();
  return thresholds;
}

}  // namespace

namespace {

// The slow path, in a bucket a threshold reaches: the thresholds from the bucket's first on
// (`i`: the count at or below its first float), and the formula itself near one.
std::uint8_t DisplayByteNear(float x, std::size_t i) {
  const auto& t = DisplayThresholds();
  while (i < t.size() && t[i] <= x) ++i;
  // The formula is monotonic only up to its rounding: within a few hundred floats of a step it
  // may go up and down again (measured: up to ~200 floats). There the formula itself decides.
  const auto bits = std::bit_cast<std::uint32_t>(x);
  const auto near = [&](float step) {
    const auto s = std::bit_cast<std::uint32_t>(step);
    return (bits > s ? bits - s : s - bits) <= kNearStep;
  };
  if ((i > 0 && near(t[i - 1])) || (i < t.size() && near(t[i]))) return DisplayByteOf(x);
  return static_cast<std::uint8_t>(i);
}

// Per bucket of 2^kBucketShift consecutive float bit patterns from 0 to kDisplaySaturated: the
// count of thresholds at or below its first float (the byte of all its floats where no
// threshold is near), with kNearBit where a threshold or its kNearStep neighbourhood reaches
// into the bucket (there DisplayByteNear decides).
constexpr int kBucketShift = 12;
constexpr std::uint16_t kNearBit = 0x100;
const std::vector<std::uint16_t>& DisplayBuckets() {
  static const std::vector<std::uint16_t> buckets = [] {
    const auto bits = [](float f) { return std::bit_cast<std::uint32_t>(f); };
    const std::uint32_t n = (bits(kDisplaySaturated) >> kBucketShift) + 1;
    std::vector<std::uint16_t> b(n, 0);
    const auto& t = DisplayThresholds();
    std::size_t i = 0;
    for (std::uint32_t k = 0; k < n; ++k) {
      const float first = std::bit_cast<float>(k << kBucketShift);
      while (i < t.size() && t[i] <= first) ++i;
      b[k] = static_cast<std::uint16_t>(i);
    }
    for (const float step : t) {
      const std::uint32_t s = bits(step);
      const std::uint32_t lo = s > kNearStep ? s - kNearStep : 0;
      for (std::uint32_t k = lo >> kBucketShift; k <= ((s + kNearStep) >> kBucketShift) && k < n;
           ++k)
        b[k] |= kNearBit;
    }
    return b;
  }();
  return buckets;
}

// The byte of 0, NaN and negatives.
std::uint8_t DisplayZero() {
  static const std::uint8_t zero = DisplayByteOf(0.f);
  return zero;
}

std::uint8_t DisplayByteFrom(const std::uint16_t* buckets, float x) {
  if (!(x > 0)) return DisplayZero();
  if (x >= kDisplaySaturated) return 255;
  const std::uint16_t b = buckets[std::bit_cast<std::uint32_t>(x) >> kBucketShift];
  return (b & kNearBit) ? DisplayByteNear(x, b & 0xFF) : static_cast<std::uint8_t>(b);
}

}  // namespace

std::uint8_t DisplayByte(float x) { return DisplayByteFrom(DisplayBuckets().data(), x); }

void DisplayBytes(std::span<const float> linear, float scale, std::span<std::uint8_t> out) {
  if (out.size() != linear.size())
    throw Error(fmt::format("DisplayBytes: {} values into {} bytes", linear.size(), out.size()));
  const std::uint16_t* buckets = DisplayBuckets().data();
  for (std::size_t i = 0; i < linear.size(); ++i)
    out[i] = DisplayByteFrom(buckets, linear[i] * scale);
}

void WriteColor(const Image<float>& rgb, const std::filesystem::path& file, int jpeg_quality) {
  cv::Mat m(rgb.height(), rgb.width(), CV_8UC3);
  for (int y = 0; y < rgb.height(); ++y) {
    auto* row = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < rgb.width(); ++x)
      for (int c = 0; c < 3; ++c) row[3 * x + (2 - c)] = DisplayByte(rgb.at(x, y, c));
  }
  Encode(m, file, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
}

void WriteDepth(const Image<float>& depth, const std::filesystem::path& file, double scale_m) {
  cv::Mat m(depth.height(), depth.width(), CV_16UC1);
  for (int y = 0; y < depth.height(); ++y) {
    auto* row = m.ptr<std::uint16_t>(y);
    for (int x = 0; x < depth.width(); ++x) {
      const double v = std::round(depth.at(x, y) / scale_m);
      row[x] = static_cast<std::uint16_t>(std::clamp(v, 0.0, 65535.0));
    }
  }
  Encode(m, file);
}

void WriteMask(const Image<std::uint8_t>& mask, const std::filesystem::path& file) {
  const cv::Mat m(mask.height(), mask.width(), CV_8UC1, const_cast<std::uint8_t*>(mask.data()));
  Encode(m, file);
}

void WriteU16(const Image<std::uint16_t>& image, const std::filesystem::path& file) {
  const cv::Mat m(image.height(), image.width(), CV_16UC1,
                  const_cast<std::uint16_t*>(image.data()));
  Encode(m, file);
}

void WriteNormal(const Image<float>& n, const std::filesystem::path& file) {
  const cv::Mat m = ToBgr8(n, [](float v) { return std::clamp(0.5f * (v + 1.f), 0.f, 1.f); });
  Encode(m, file);
}

void WriteLinear(const Image<float>& rgb, const std::filesystem::path& file) {
  const cv::Mat m = ToBgr8(rgb, SrgbOetf);
  Encode(m, file);
}

Image<std::uint16_t> ReadU16(const std::filesystem::path& file) {
  const cv::Mat m = Decode(file, cv::IMREAD_UNCHANGED);
  if (m.type() != CV_16UC1)
    throw Error(fmt::format("{}: expected a 16-bit single-channel PNG", file.string()));
  Image<std::uint16_t> img(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) img.at(x, y) = m.ptr<std::uint16_t>(y)[x];
  return img;
}

Image<std::uint8_t> ReadMask(const std::filesystem::path& file) {
  const cv::Mat m = Decode(file, cv::IMREAD_GRAYSCALE);
  Image<std::uint8_t> img(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) img.at(x, y) = m.ptr<std::uint8_t>(y)[x];
  return img;
}

}  // namespace cad2skill::render
