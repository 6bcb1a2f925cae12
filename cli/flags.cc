#include "cli/flags.h"

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "cli/commands.h"
#include "core/error.h"

namespace cad2skill::cli {

void ConfigFlags::Add(CLI::App& app, bool required) {
  auto* opt = app.add_option("--config", file, "YAML config file");
  if (required) opt->required();
  app.add_option("--set", overrides, "override a config value: key.path=value (repeatable)");
}

CLI::Validator FiniteRange(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double v = 0;
        try {
          std::size_t used = 0;
          v = std::stod(text, &used);
          if (used != text.size()) return "not a number: " + text;
        } catch (const std::exception&) {
          return "not a number: " + text;
        }
        if (!std::isfinite(v) || v < lo || v > hi)
          return fmt::format("Value {} not in range [{} - {}]", text, lo, hi);
        return {};
      },
      fmt::format("FLOAT in [{} - {}]", lo, hi));
}

void ParseSize(const std::string& size, int* w, int* h) {
  char x = 0;
  std::istringstream in(size);
  if (!(in >> *w >> x >> *h) || x != 'x' || *w <= 0 || *h <= 0 || !in.eof())
    throw UsageError("--size: expected WxH with positive integers, got '" + size + "'");
  if (*w > kMaxSide || *h > kMaxSide)
    throw UsageError(fmt::format("--size: {}: each side at most {} pixels", size, kMaxSide));
}

std::function<void()> AddRenderOverrideFlags(CLI::App& app, dataset::RenderOverrides* overrides) {
  auto size = std::make_shared<std::string>();
  app.add_option("--views", overrides->views, "camera views per scene (default: config)")
      ->check(CLI::Range(1, kMaxViews));
  app.add_option("--spp", overrides->spp, "samples per pixel (default: config)")
      ->check(CLI::Range(1, kMaxSpp));
  app.add_option("--renderer", overrides->renderer,
                 "pathtrace or raster (default: config render.renderer)")
      ->check(CLI::IsMember({"pathtrace", "raster"}));
  app.add_option("--size", *size, "image size WxH, e.g. 640x480 (default: config)");
  return [size, overrides] {
    if (!size->empty()) ParseSize(*size, &overrides->width, &overrides->height);
  };
}

std::vector<std::string> SplitList(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, sep);)
    if (!item.empty()) out.push_back(item);
  return out;
}

Eigen::Vector3d ParsePoint(const std::string& text, const std::string& flag) {
  std::istringstream in(text);
  Eigen::Vector3d p;
  char c1 = 0, c2 = 0;
  if (!(in >> p.x() >> c1 >> p.y() >> c2 >> p.z()) || c1 != ',' || c2 != ',' || !in.eof() ||
      !p.allFinite())
    throw UsageError(flag + ": expected x,y,z in metres, got '" + text + "'");
  return p;
}

}  // namespace cad2skill::cli
