#include "core/camera.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io.h"

namespace cad2skill {

CameraIntrinsics CameraIntrinsics::Resized(int new_width, int new_height) const {
  CameraIntrinsics c = *this;
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  c.width = new_width;
  c.height = new_height;
  c.fx = fx * sx;
  c.fy = fy * sy;
  // Pixel centres at integers: the continuous image edge -0.5 maps to -0.5.
  c.cx = (cx + 0.5) * sx - 0.5;
  c.cy = (cy + 0.5) * sy - 0.5;
  return c;
}

CameraIntrinsics ReadIntrinsicsJson(const std::filesystem::path& file) {
  const std::string text = ReadFile(file);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", file.string(), e.what()));
  }
  const auto number = [&](std::initializer_list<const char*> keys) {
    for (const char* k : keys) {
      if (j.contains(k)) {
        if (!j[k].is_number()) {
          throw Error(fmt::format("{}: key '{}' must be a number", file.string(), k));
        }
        return j[k].get<double>();
      }
    }
    throw Error(fmt::format("{}: missing key '{}'", file.string(), *keys.begin()));
  };
  CameraIntrinsics c;
  c.width = static_cast<int>(number({"width"}));
  c.height = static_cast<int>(number({"height"}));
  c.fx = number({"fx"});
  c.fy = number({"fy"});
  c.cx = number({"ppx", "cx"});
  c.cy = number({"ppy", "cy"});
  if (c.width <= 0 || c.height <= 0 || !(c.fx > 0) || !(c.fy > 0)) {
    throw Error(fmt::format("{}: width, height, fx and fy must be positive", file.string()));
  }
  return c;
}

}  // namespace cad2skill
