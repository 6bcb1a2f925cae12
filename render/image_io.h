// Encoding render outputs: linear radiance through a filmic tone curve to 8-bit sRGB (JPEG or
// PNG), 16-bit depth PNGs with a scale, 8- and 16-bit masks. Files are written atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

#include "core/image.h"

namespace cad2skill::render {

// ACES-fitted filmic curve then the sRGB transfer function: linear radiance to [0, 1].
float DisplayValue(float linear);
// The display byte of a linear value: round(255 * DisplayValue(linear)), with NaN and
// negatives 0 and beyond 1e6 255: the same bytes as the formula (checked on every float below
// 1e6), without its power function per channel. Each run of 4,096 consecutive floats has its
// byte in a table, found from the 255 thresholds where the byte changes (found once, by
// bisection over the floats with DisplayValue itself); in a run a threshold falls in, the
// thresholds decide, and within 512 floats of one (where the formula's rounding makes it step
// back and forth) the formula itself.
std::uint8_t DisplayByte(float linear);
// DisplayByte(scale * linear[i]) into out[i], for a whole image.
void DisplayBytes(std::span<const float> linear, float scale, std::span<std::uint8_t> out);

// Writes linear RGB as an 8-bit sRGB image; the format follows the extension (.jpg or .png).
void WriteColor(const Image<float>& linear_rgb, const std::filesystem::path& file,
                int jpeg_quality = 95);
// Writes depth (metres) as a 16-bit PNG of depth / depth_scale_m (0 where no depth).
void WriteDepth(const Image<float>& depth_m, const std::filesystem::path& file,
                double depth_scale_m);
void WriteMask(const Image<std::uint8_t>& mask, const std::filesystem::path& file);
void WriteU16(const Image<std::uint16_t>& image, const std::filesystem::path& file);
// Unit normals as 8-bit PNG: (n + 1) / 2.
void WriteNormal(const Image<float>& normal, const std::filesystem::path& file);
// A [0, 1] linear image (albedo) as 8-bit sRGB PNG, without the tone curve.
void WriteLinear(const Image<float>& rgb, const std::filesystem::path& file);

Image<std::uint16_t> ReadU16(const std::filesystem::path& file);
Image<std::uint8_t> ReadMask(const std::filesystem::path& file);

}  // namespace cad2skill::render
