// Test helper: tiny ONNX models with a known output, built with the project's graph builder.
#pragma once

#include <string>
#include <vector>

#include "detect/onnx_builder.h"

namespace cad2skill::testing {

// A model whose (1, channels, N) output is `values` (channel-major) whatever the image: zero 1x1
// convolutions per stride 8/16/32, reshaped and concatenated, plus a full-shape constant.
// `anchors_override` drops the last level and declares that many anchors (a wrong contract);
// `dynamic` writes symbolic input axes.
inline std::string ConstantOutputModel(int size, int channels, const std::vector<float>& values,
                                       const std::string& names, const std::string& task = "obb",
                                       bool dynamic = false, int anchors_override = 0,
                                       int score_from_red = -1) {
  detect::OnnxGraphBuilder b;
  b.Input("images", {1, 3, dynamic ? -1 : size, dynamic ? -1 : size});
  std::vector<std::string> levels;
  int n = 0;
  for (int s : {8, 16, 32}) {
    const std::int64_t g = size / s;
    // score_from_red >= 0: that output channel is the input's first (red) channel at each
    // anchor's pixel, so the output depends on the preprocessing.
    std::vector<float> weights(static_cast<std::size_t>(channels * 3), 0.0f);
    if (score_from_red >= 0) weights[static_cast<std::size_t>(score_from_red * 3)] = 1.0f;
    const std::string w = b.Initializer(b.UniqueName("w"), {channels, 3, 1, 1}, weights);
    const std::string c = b.Node("Conv", {"images", w},
                                 {{"kernel_shape", std::vector<std::int64_t>{1, 1}},
                                  {"strides", std::vector<std::int64_t>{s, s}}});
    levels.push_back(
        b.Node("Reshape", {c, b.InitializerInt64(b.UniqueName("s"), {3}, {1, channels, g * g})}));
    n += static_cast<int>(g * g);
  }
  if (anchors_override) {
    levels.pop_back();
    n = anchors_override;
  }
  const std::string cat = b.Node("Concat", levels, {{"axis", std::int64_t{2}}});
  b.Node("Add", {cat, b.Initializer("k", {1, channels, n}, values)}, {}, {"output0"});
  b.Output("output0", {1, channels, n});
  if (!names.empty()) b.Metadata("names", names);
  b.Metadata("task", task);
  b.Metadata("imgsz", "[" + std::to_string(size) + ", " + std::to_string(size) + "]");
  return b.Serialize();
}

}  // namespace cad2skill::testing
