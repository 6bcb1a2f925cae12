#include "core/ziggurat.h"

#include <array>
#include <cmath>
#include <cstdint>

namespace cad2skill {
namespace {

constexpr int kLayers = 128;
constexpr double kR = 3.442619855899;          // the base layer's right edge
constexpr double kArea = 9.91256303526217e-3;  // each layer's area (f(x) = exp(-x^2 / 2))

// x[i]: the right edge of layer i (x[0] the base's equivalent width, x[kLayers] = 0), and
// ratio[i] = x[i + 1] / x[i]: below it a point of layer i lies inside the curve for sure.
struct Tables {
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers> ratio{};
  Tables() {
    double f = std::exp(-0.5 * kR * kR);
    x[0] = kArea / f;
    x[1] = kR;
    x[kLayers] = 0;
    for (int i = 2; i < kLayers; ++i) {
      x[static_cast<std::size_t>(i)] = std::sqrt(-2 * std::log(kArea / x[i - 1] + f));
      f = std::exp(-0.5 * x[static_cast<std::size_t>(i)] * x[static_cast<std::size_t>(i)]);
    }
    for (std::size_t i = 0; i < kLayers; ++i) ratio[i] = x[i + 1] / x[i];
  }
};

const Tables& ZigguratTables() {
  static const Tables t;
  return t;
}

}  // namespace

double ZigguratNormal(Rng& rng) {
  const Tables& t = ZigguratTables();
  for (;;) {
    const std::uint64_t bits = rng.NextU64();
    const auto i = static_cast<std::size_t>(bits & (kLayers - 1));
    // The top 53 bits, as a uniform in [-1, 1).
    const double u = static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;
    if (std::abs(u) < t.ratio[i]) return u * t.x[i];
    if (i == 0) {
      // The tail beyond kR (Marsaglia 1964): exponential proposals accepted against the curve.
      double a, b;
      do {
        a = std::log(1.0 - rng.Uniform()) / kR;  // <= 0
        b = std::log(1.0 - rng.Uniform());
      } while (-2 * b < a * a);
      return u < 0 ? a - kR : kR - a;
    }
    // A wedge of layer i: accept under the curve between the layer's edges.
    const double x = u * t.x[i];
    const double f0 = std::exp(-0.5 * (t.x[i] * t.x[i] - x * x));
    const double f1 = std::exp(-0.5 * (t.x[i + 1] * t.x[i + 1] - x * x));
    if (f1 + rng.Uniform() * (f0 - f1) < 1.0) return x;
  }
}

}  // namespace cad2skill
