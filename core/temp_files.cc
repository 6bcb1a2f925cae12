#include "core/temp_files.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>

namespace cad2skill {

bool IsOurTemporary(const std::filesystem::path& file) {
  const std::string name = file.filename().string();
  const auto at = name.rfind(".tmp-");
  if (at == std::string::npos || at + 5 >= name.size()) return false;
  const std::string pid = name.substr(at + 5);
  const bool digits =
      std::all_of(pid.begin(), pid.end(), [](unsigned char c) { return std::isdigit(c); });
  if (!digits && pid != "link") return false;  // ".tmp-link": the dataset's symlink swaps
  const std::filesystem::path written = name.substr(0, at);
  static const std::array<const char*, 12> kKinds = {".png",    ".jpg", ".txt",  ".json",
                                                     ".yaml",   ".csv", ".pt",   ".onnx",
                                                     ".script", ".md",  ".html", ".mp4"};
  const std::string ext = written.extension().string();
  return !written.stem().empty() && std::find(kKinds.begin(), kKinds.end(), ext) != kKinds.end();
}

}  // namespace cad2skill
