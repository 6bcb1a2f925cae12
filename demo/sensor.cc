#include "demo/sensor.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace cad2skill::demo {

Image<std::uint16_t> SimulateDepth(const SensorConfig& c, const SensorInputs& in, Rng& rng) {
  const Image<float>& depth = *in.depth;
  const int w = depth.width(), h = depth.height();
  // Depth edges: a step to a neighbour (or a neighbour without depth), dilated by the radius.
  Image<std::uint8_t> edge(w, h, 1, 0);
  if (c.edges) {
    Image<std::uint8_t> step(w, h, 1, 0);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const float z = depth.at(x, y);
        if (!(z > 0)) continue;
        const auto differs = [&](int u, int v) {
          if (u < 0 || v < 0 || u >= w || v >= h) return false;
          const float n = depth.at(u, v);
          return !(n > 0) || std::abs(n - z) > c.edge_step_m;
        };
        step.at(x, y) =
            differs(x - 1, y) || differs(x + 1, y) || differs(x, y - 1) || differs(x, y + 1);
      }
    }
    const int r = c.edge_radius_px == 0
                      ? 0
                      : std::max(1, static_cast<int>(std::lround(c.edge_radius_px * w / 1280.0)));
    Image<std::uint8_t> horizontal(w, h, 1, 0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int d = -r; d <= r && !horizontal.at(x, y); ++d)
          horizontal.at(x, y) = x + d >= 0 && x + d < w && step.at(x + d, y);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int d = -r; d <= r && !edge.at(x, y); ++d)
          edge.at(x, y) = y + d >= 0 && y + d < h && horizontal.at(x, y + d);
  }
  Image<std::uint16_t> out(w, h, 1, 0);
  const double max_units = 65535.0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      // Same number of draws for every pixel: the stream never depends on which effects fire.
      const double u = rng.Uniform();
      const double g = rng.Normal();
      const float z = depth.at(x, y);
      if (!(z > 0) || z < c.min_range_m || z > c.max_range_m) continue;
      double keep = 1.0;
      if (c.edges && edge.at(x, y)) keep *= 1 - c.edge_probability;
      if (c.dark && in.albedo_luminance && in.albedo_luminance->at(x, y) < c.dark_luminance)
        keep *= 1 - c.dark_probability;
      if (c.specular && in.specular && in.specular->at(x, y) > c.specular_threshold)
        keep *= 1 - c.specular_probability;
      if (c.motion && in.angular_speed) {
        const double s = in.angular_speed->at(x, y);
        const double p = std::clamp(
            (s - c.motion_start_radps) / (c.motion_full_radps - c.motion_start_radps), 0.0, 1.0);
        keep *= 1 - p;
      }
      if (u >= keep) continue;
      double zn = z;
      if (c.noise) zn += g * (c.noise_sigma_m + c.noise_sigma_per_m2 * zn * zn);
      const double units = std::round(zn / c.depth_scale);
      if (units < 1 || units > max_units) continue;
      out.at(x, y) = static_cast<std::uint16_t>(units);
    }
  }
  return out;
}

}  // namespace cad2skill::demo
