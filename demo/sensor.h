// A depth camera's imperfections applied to exact depth, each switchable (SensorConfig): noise
// that grows with distance (sigma = a + b z^2), lost readings at depth edges, on dark and on
// specular surfaces and on fast motion, the range limits, and quantisation to depth_scale.
#pragma once

#include <cstdint>

#include "core/image.h"
#include "core/rng.h"
#include "demo/demo_config.h"

namespace cad2skill::demo {

struct SensorInputs {
  const Image<float>* depth = nullptr;             // exact planar depth, metres (0: nothing)
  const Image<float>* albedo_luminance = nullptr;  // of the surface's base colour
  const Image<float>* specular = nullptr;          // radiance of the lights' highlight
  const Image<float>* angular_speed = nullptr;     // image-plane speed of the surface, rad/s
};

// Depth in units of config.depth_scale (0 = invalid). Draws from `rng` in pixel order (per
// pixel a uniform for the dropout and a ZigguratNormal for the noise, whichever effects fire),
// so the result depends only on the inputs and the generator's state. Inputs of another size
// than the depth are refused.
Image<std::uint16_t> SimulateDepth(const SensorConfig& config, const SensorInputs& in, Rng& rng);

}  // namespace cad2skill::demo
