// Checks an image file's structure before a decoder sees it: libjpeg decodes a cut JPEG with
// only a message on stderr ("Premature end of JPEG file") and grey rows, and OpenCV asserts on a
// 60000 x 60000 PNG. One check for every reader of user images (detect, val, recordings,
// datasets, textures).
#pragma once

#include <cstdint>
#include <filesystem>

namespace cad2skill {

struct ImageFileInfo {
  int width = 0;  // 0 when the format's header is not parsed here (neither JPEG nor PNG)
  int height = 0;
};

// Images larger than this many pixels (16384 x 16384) are refused.
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t{1} << 28;

// For JPEG: the segments up to the end-of-image marker, the frame's size; for PNG: the chunks
// up to IEND, the header's size. Throws Error naming the file and what is wrong (missing,
// empty, cut short, a zero or too large size). Other formats are left to the decoder.
ImageFileInfo CheckImageFile(const std::filesystem::path& file,
                             std::uint64_t max_pixels = kMaxImagePixels);

}  // namespace cad2skill
