// Flag helpers shared by the command groups: bounded counts, finite ranges, sizes, lists and
// points as users type them; each parse error is a UsageError naming the flag and the value.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "dataset/render_scenes.h"

namespace cad2skill::cli {

// Counts a user types are bounded (a typo of 2000000000 scenes must not allocate for them).
constexpr int kMaxScenes = 1000000, kMaxViews = 100000, kMaxSpp = 65536, kMaxSide = 16384;

// A real number in [lo, hi], NaN and infinities refused (CLI::Range lets NaN through).
CLI::Validator FiniteRange(double lo, double hi);

// "WxH" into width and height, each side 1 to kMaxSide pixels; throws UsageError.
void ParseSize(const std::string& size, int* w, int* h);

// --views, --spp, --renderer and --size into `overrides` (each defaults to the config's). Call
// the returned function before the overrides are used: it parses --size.
std::function<void()> AddRenderOverrideFlags(CLI::App& app, dataset::RenderOverrides* overrides);

// Items of `text` split at `sep`, empty ones dropped.
std::vector<std::string> SplitList(const std::string& text, char sep);

// "x,y,z" in metres; throws UsageError naming the flag.
Eigen::Vector3d ParsePoint(const std::string& text, const std::string& flag);

}  // namespace cad2skill::cli
