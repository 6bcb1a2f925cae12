#include "core/image_check.h"

#include <algorithm>
#include <string>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill {
namespace {

std::uint32_t Be16(const std::string& b, std::size_t at) {
  return (std::uint32_t(std::uint8_t(b[at])) << 8) | std::uint8_t(b[at + 1]);
}

std::uint32_t Be32(const std::string& b, std::size_t at) {
  return (Be16(b, at) << 16) | Be16(b, at + 2);
}

// JPEG: markers from SOI to EOI; an SOS segment is followed by entropy-coded data, in which
// 0xFF is followed by 0x00 (a stuffed byte) or a restart marker.
ImageFileInfo CheckJpeg(const std::string& b, const std::string& f) {
  const std::size_t n = b.size();
  auto cut = [&](const char* where) {
    return Error(fmt::format(
        "{}: JPEG file is cut short ({}, {} bytes): it ends before its end-of-image marker", f,
        where, n));
  };
  ImageFileInfo info;
  std::size_t pos = 2;
  for (;;) {
    while (pos < n && std::uint8_t(b[pos]) != 0xFF) ++pos;  // libjpeg skips stray bytes too
    while (pos < n && std::uint8_t(b[pos]) == 0xFF) ++pos;  // fill bytes
    if (pos >= n) throw cut("between segments");
    const std::uint8_t marker = std::uint8_t(b[pos++]);
    if (marker == 0xD9) break;                                           // EOI
    if ((marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;  // no length
    if (pos + 2 > n) throw cut("in a segment header");
    const std::uint32_t len = Be16(b, pos);
    if (len < 2) throw Error(fmt::format("{}: JPEG segment of length {} (corrupt file)", f, len));
    if (pos + len > n) throw cut("inside a segment");
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof && len >= 7 && info.width == 0) {
      info.height = static_cast<int>(Be16(b, pos + 3));
      info.width = static_cast<int>(Be16(b, pos + 5));
    }
    pos += len;
    if (marker != 0xDA) continue;  // SOS: the scan's data follows
    for (;;) {
      while (pos < n && std::uint8_t(b[pos]) != 0xFF) ++pos;
      if (pos + 1 >= n) throw cut("inside the image data");
      const std::uint8_t next = std::uint8_t(b[pos + 1]);
      if (next == 0x00 || (next >= 0xD0 && next <= 0xD7) || next == 0xFF) {
        pos += next == 0xFF ? 1 : 2;
        continue;
      }
      break;
    }
  }
  if (info.width == 0 && info.height == 0)
    throw Error(fmt::format("{}: JPEG file has no frame header (corrupt file)", f));
  return info;
}

// PNG: the IHDR chunk first, then chunks by their lengths up to IEND.
ImageFileInfo CheckPng(const std::string& b, const std::string& f) {
  const std::size_t n = b.size();
  ImageFileInfo info;
  std::size_t pos = 8;
  bool first = true;
  for (;;) {
    if (pos + 8 > n)
      throw Error(
          fmt::format("{}: PNG file is cut short ({} bytes): it ends before its IEND chunk", f, n));
    const std::uint64_t len = Be32(b, pos);
    const std::string type = b.substr(pos + 4, 4);
    if (pos + 12 + len > n)
      throw Error(fmt::format(
          "{}: PNG file is cut short ({} bytes): chunk '{}' needs {} bytes more than the file "
          "holds",
          f, n, type, pos + 12 + len - n));
    if (first) {
      if (type != "IHDR" || len < 8)
        throw Error(fmt::format("{}: PNG file does not start with its IHDR chunk", f));
      info.width = static_cast<int>(std::min<std::uint32_t>(Be32(b, pos + 8), 1u << 31));
      info.height = static_cast<int>(std::min<std::uint32_t>(Be32(b, pos + 12), 1u << 31));
      first = false;
    }
    pos += 12 + static_cast<std::size_t>(len);
    if (type == "IEND") break;
  }
  return info;
}

}  // namespace

ImageFileInfo CheckImageFile(const std::filesystem::path& file, std::uint64_t max_pixels) {
  const std::string f = file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw Error(fmt::format("{}: image file not found (or not a file)", f));
  const std::string b = ReadFile(file);
  if (b.empty()) throw Error(fmt::format("{}: image file is empty", f));
  ImageFileInfo info;
  const std::string_view png_magic("\x89PNG\r\n\x1a\n", 8);
  if (b.size() >= 2 && std::uint8_t(b[0]) == 0xFF && std::uint8_t(b[1]) == 0xD8) {
    info = CheckJpeg(b, f);
  } else if (png_magic.substr(0, std::min(b.size(), png_magic.size())) ==
             std::string_view(b).substr(0, std::min(b.size(), png_magic.size()))) {
    if (b.size() < png_magic.size())
      throw Error(fmt::format("{}: PNG file is cut short ({} bytes)", f, b.size()));
    info = CheckPng(b, f);
  } else if (b.size() == 1 && std::uint8_t(b[0]) == 0xFF) {
    throw Error(fmt::format("{}: JPEG file is cut short (1 byte)", f));
  } else {
    return info;
  }
  if (info.width <= 0 || info.height <= 0)
    throw Error(fmt::format("{}: image of {} x {} pixels", f, info.width, info.height));
  if (std::uint64_t(info.width) * std::uint64_t(info.height) > max_pixels)
    throw Error(fmt::format("{}: image of {} x {} pixels is larger than the {} pixels read here", f,
                            info.width, info.height, max_pixels));
  return info;
}

}  // namespace cad2skill
