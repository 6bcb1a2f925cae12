#include "demo/sensor.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "core/ziggurat.h"

namespace cad2skill::demo {
namespace {

// out[x] = 1 where in[x - r .. x + r] (clipped to the row) holds a 1.
void DilateRow(const std::uint8_t* in, int w, int r, std::uint8_t* out) {
  std::copy(in, in + w, out);
  for (int d = 1; d <= r && d < w; ++d) {
    for (int x = 0; x + d < w; ++x) out[x] |= in[x + d];
    for (int x = d; x < w; ++x) out[x] |= in[x - d];
  }
}

// Pixels within `r` (a square) of a depth step: a 4-neighbour whose depth differs by more than
// `step_m`, or one without depth.
Image<std::uint8_t> DepthEdges(const Image<float>& depth, double step_m, int r) {
  const int w = depth.width(), h = depth.height();
  Image<std::uint8_t> step(w, h, 1, 0);
  const auto differs = [step_m](float z, float n) { return !(n > 0) || std::abs(n - z) > step_m; };
  for (int y = 0; y < h; ++y) {
    const float* row = &depth.at(0, y);
    const float* up = y > 0 ? &depth.at(0, y - 1) : nullptr;
    const float* down = y + 1 < h ? &depth.at(0, y + 1) : nullptr;
    std::uint8_t* s = &step.at(0, y);
    for (int x = 0; x < w; ++x) {
      const float z = row[x];
      if (!(z > 0)) continue;
      s[x] = (x > 0 && differs(z, row[x - 1])) || (x + 1 < w && differs(z, row[x + 1])) ||
             (up && differs(z, up[x])) || (down && differs(z, down[x]));
    }
  }
  Image<std::uint8_t> horizontal(w, h, 1, 0);
  for (int y = 0; y < h; ++y) DilateRow(&step.at(0, y), w, r, &horizontal.at(0, y));
  Image<std::uint8_t> edge(w, h, 1, 0);
  for (int y = 0; y < h; ++y) {
    std::uint8_t* e = &edge.at(0, y);
    for (int v = std::max(0, y - r); v <= std::min(h - 1, y + r); ++v) {
      const std::uint8_t* hr = &horizontal.at(0, v);
      for (int x = 0; x < w; ++x) e[x] |= hr[x];
    }
  }
  return edge;
}

}  // namespace

Image<std::uint16_t> SimulateDepth(const SensorConfig& c, const SensorInputs& in, Rng& rng) {
  const Image<float>& depth = *in.depth;
  const int w = depth.width(), h = depth.height();
  const std::pair<const Image<float>*, const char*> others[] = {
      {in.albedo_luminance, "albedo luminance"},
      {in.specular, "specular"},
      {in.angular_speed, "angular speed"}};
  for (const auto& [other, what] : others)
    if (other && (other->width() != w || other->height() != h))
      throw Error(fmt::format("depth sensor: {} of {} x {} for depth of {} x {}", what,
                              other->width(), other->height(), w, h));
  const int r = c.edge_radius_px == 0
                    ? 0
                    : std::max(1, static_cast<int>(std::lround(c.edge_radius_px * w / 1280.0)));
  const Image<std::uint8_t> edge =
      c.edges ? DepthEdges(depth, c.edge_step_m, r) : Image<std::uint8_t>();
  const float* dark = c.dark && in.albedo_luminance ? in.albedo_luminance->data() : nullptr;
  const float* specular = c.specular && in.specular ? in.specular->data() : nullptr;
  const float* speed = c.motion && in.angular_speed ? in.angular_speed->data() : nullptr;
  const double motion_span = c.motion_full_radps - c.motion_start_radps;
  Image<std::uint16_t> out(w, h, 1, 0);
  const float* z_in = depth.data();
  const std::uint8_t* edge_in = edge.empty() ? nullptr : edge.data();
  std::uint16_t* units_out = out.data();
  const std::size_t n = depth.size();
  for (std::size_t i = 0; i < n; ++i) {
    // The same draws for every pixel whichever effects fire: the stream never depends on them.
    const double u = rng.Uniform();
    const double g = ZigguratNormal(rng);
    const float z = z_in[i];
    if (!(z > 0) || z < c.min_range_m || z > c.max_range_m) continue;
    double keep = 1.0;
    if (edge_in && edge_in[i]) keep *= 1 - c.edge_probability;
    if (dark && dark[i] < c.dark_luminance) keep *= 1 - c.dark_probability;
    if (specular && specular[i] > c.specular_threshold) keep *= 1 - c.specular_probability;
    if (speed) keep *= 1 - std::clamp((speed[i] - c.motion_start_radps) / motion_span, 0.0, 1.0);
    if (u >= keep) continue;
    double zn = z;
    if (c.noise) zn += g * (c.noise_sigma_m + c.noise_sigma_per_m2 * zn * zn);
    const double units = zn / c.depth_scale + 0.5;  // truncated: rounded to the nearest unit
    if (!(units >= 1.0) || units >= 65536.0) continue;
    units_out[i] = static_cast<std::uint16_t>(units);
  }
  return out;
}

}  // namespace cad2skill::demo
