#include "render/denoise.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "render/image_io.h"

namespace cad2skill::render {

namespace {

// Runs fn(y, scratch) for every row y on `threads` threads, each with its own scratch: rows are
// independent and each is computed by the same operations whichever thread takes it, so the
// result does not depend on the thread count.
template <typename Scratch, typename Fn>
void ParallelRows(int h, int threads, const Fn& fn) {
  std::atomic<int> next_row{0};
  const auto run = [&] {
    Scratch scratch;
    for (int y = next_row++; y < h; y = next_row++) fn(y, scratch);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run);
  run();
  for (auto& t : pool) t.join();
}

float AsFloat(std::uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
std::uint32_t AsBits(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

// exp(x) to about 2e-7 relative for x in [-87, 88] (0 below), branch-free so that the a-trous
// taps vectorize: x log2(e) = i + f with i the nearest integer (f in [-0.5, 0.5]), 2^f by its
// Taylor series to the 7th term (error < 2e-7 there), 2^i in the exponent bits.
inline float FastExp(float x) {
  x = x < -87.0f ? -87.0f : x;
  x = x > 88.0f ? 88.0f : x;
  const float t = x * 1.44269504089f;
  constexpr float kRound = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer
  const float ri = (t + kRound) - kRound;
  const float f = (t - ri) * 0.69314718056f;  // in [-0.347, 0.347]
  const float p =
      1.0f + f * (1.0f + f * (0.5f + f * (1.0f / 6 +
                                          f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720))))));
  const auto i = static_cast<std::int32_t>(ri);
  return p * AsFloat(static_cast<std::uint32_t>(i + 127) << 23);
}

// log(x) to about 1e-8 absolute for normal positive x, branch-free: x = m 2^e with m in
// [sqrt(1/2), sqrt(2)), log(m) = 2 atanh((m - 1) / (m + 1)) by its series to the 9th power.
inline float FastLog(float x) {
  const std::uint32_t bits = AsBits(x);
  std::int32_t e = static_cast<std::int32_t>((bits >> 23) & 255u) - 127;
  float m = AsFloat((bits & 0x7FFFFFu) | 0x3F800000u);  // in [1, 2)
  const std::int32_t high = m > 1.41421356f;            // 0 or 1 (no branch)
  m *= 1.0f - 0.5f * static_cast<float>(high);
  e += high;
  const float u = (m - 1.0f) / (m + 1.0f);
  const float u2 = u * u;
  const float series =
      2.0f * u * (1.0f + u2 * (1.0f / 3 + u2 * (1.0f / 5 + u2 * (1.0f / 7 + u2 * (1.0f / 9)))));
  return static_cast<float>(e) * 0.69314718056f + series;
}

struct RowSums {
  std::vector<float> s0, s1, s2, w, v;
};

// One tap offset applied to the pixels x0..x1 of a row: the edge-stopping weight of each
// pixel's tap (p: the row's pixels, q: the pixels one tap offset away), accumulated into the
// row's sums. Every plane is a parameter of its own, restrict-qualified, so that GCC vectorizes
// the loop (it is branch-free; see render/CMakeLists.txt for -fno-trapping-math). Cloned for
// AVX-512 (16 pixels a step), AVX2 (8) and the baseline (4): the same bytes from each.
[[gnu::noinline, gnu::target_clones("avx512f", "avx2", "default")]] void AccumulateTaps(
    int x0, int x1, float k, float sigma_n, float inv_sigma_a2, const float* __restrict pnx,
    const float* __restrict pny, const float* __restrict pnz, const float* __restrict qnx,
    const float* __restrict qny, const float* __restrict qnz, const float* __restrict pax,
    const float* __restrict pay, const float* __restrict paz, const float* __restrict qax,
    const float* __restrict qay, const float* __restrict qaz, const float* __restrict pz,
    const float* __restrict qz, const float* __restrict pid, const float* __restrict qid,
    const float* __restrict pl, const float* __restrict ql, const float* __restrict pinvz,
    const float* __restrict pinvl, const float* __restrict q0, const float* __restrict q1,
    const float* __restrict q2, const float* __restrict qv, float* __restrict s0,
    float* __restrict s1, float* __restrict s2, float* __restrict sw, float* __restrict sv) {
  for (int x = x0; x < x1; ++x) {
    const float cos_n = pnx[x] * qnx[x] + pny[x] * qny[x] + pnz[x] * qnz[x];
    const float da0 = pax[x] - qax[x], da1 = pay[x] - qay[x], da2 = paz[x] - qaz[x];
    // All edge-stopping weights in one exponential: normal^sigma_n, depth, albedo and
    // luminance.
    const float exponent =
        sigma_n * FastLog(cos_n > 1e-30f ? cos_n : 1e-30f) - std::abs(pz[x] - qz[x]) * pinvz[x] -
        (da0 * da0 + da1 * da1 + da2 * da2) * inv_sigma_a2 - std::abs(pl[x] - ql[x]) * pinvl[x];
    // 1 for a tap on the same instance facing the same side, else 0 (no branch).
    const float same = static_cast<float>((qid[x] == pid[x]) & (cos_n > 0.0f));
    const float wt = same * k * FastExp(exponent);
    s0[x] += wt * q0[x];
    s1[x] += wt * q1[x];
    s2[x] += wt * q2[x];
    sw[x] += wt;
    sv[x] += wt * wt * qv[x];
  }
}

struct NoScratch {};

constexpr float kEps = 1e-3f;
// The B3 spline's taps.
constexpr float kKernel[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};

// The guides and the demodulated colour as planes (one float per pixel each), so that a row of
// taps is a run of contiguous values.
struct Planes {
  int w = 0, h = 0, threads = 1;
  std::size_t n = 0;
  std::vector<float> nx, ny, nz, ax, ay, az, depth, inst;
  std::vector<float> c0, c1, c2, lum, var;

  float LuminanceAt(std::size_t i) const { return Luminance(Eigen::Vector3f(c0[i], c1[i], c2[i])); }
  void UpdateLuminance() {
    for (std::size_t i = 0; i < n; ++i) lum[i] = LuminanceAt(i);
  }
};

// Demodulate: filter irradiance-like values (colour over albedo) so that texture detail is kept.
Planes Demodulate(const RenderResult& r, int threads) {
  Planes p;
  p.w = r.color.width();
  p.h = r.color.height();
  p.threads = threads;
  const int w = p.w;
  p.n = static_cast<std::size_t>(p.w) * static_cast<std::size_t>(p.h);
  for (auto* v : {&p.nx, &p.ny, &p.nz, &p.ax, &p.ay, &p.az, &p.depth, &p.inst, &p.c0, &p.c1, &p.c2,
                  &p.lum, &p.var})
    v->resize(p.n);
  const Image<float>& albedo = r.sample_albedo.empty() ? r.albedo : r.sample_albedo;
  ParallelRows<NoScratch>(p.h, threads, [&](int y, NoScratch&) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      p.nx[i] = r.normal.at(x, y, 0);
      p.ny[i] = r.normal.at(x, y, 1);
      p.nz[i] = r.normal.at(x, y, 2);
      p.ax[i] = albedo.at(x, y, 0);
      p.ay[i] = albedo.at(x, y, 1);
      p.az[i] = albedo.at(x, y, 2);
      p.depth[i] = r.depth.at(x, y);
      p.inst[i] = static_cast<float>(r.instance.at(x, y));  // exact: ids are 16-bit
      p.c0[i] = r.color.at(x, y, 0) / std::max(kEps, p.ax[i]);
      p.c1[i] = r.color.at(x, y, 1) / std::max(kEps, p.ay[i]);
      p.c2[i] = r.color.at(x, y, 2) / std::max(kEps, p.az[i]);
      const float a = std::max(kEps, Luminance(Eigen::Vector3f(p.ax[i], p.ay[i], p.az[i])));
      p.var[i] = r.variance.at(x, y) / (a * a);
    }
  });
  p.UpdateLuminance();
  return p;
}

// Fireflies: a pixel far brighter than all of its 3x3 neighbours (beyond their mean plus
// `sigmas` standard deviations) is scaled down to that bound before filtering; at low sample
// counts these outliers would otherwise survive the luminance edge-stopping.
void ClampFireflies(Planes& p, float sigmas) {
  const int w = p.w, h = p.h;
  std::vector<float> scale(p.n, 1.0f);
  ParallelRows<NoScratch>(h, p.threads, [&](int y, NoScratch&) {
    for (int x = 0; x < w; ++x) {
      float sum = 0, sum2 = 0;
      int count = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if ((dx == 0 && dy == 0) || qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
          const float l = p.lum[static_cast<std::size_t>(qy) * w + qx];
          sum += l;
          sum2 += l * l;
          ++count;
        }
      }
      const float mean = sum / count;
      const float sd = std::sqrt(std::max(0.f, sum2 / count - mean * mean));
      const float bound = mean + sigmas * sd + 1e-3f;
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (p.lum[i] > bound) scale[i] = bound / p.lum[i];
    }
  });
  for (std::size_t i = 0; i < p.n; ++i) {
    if (scale[i] == 1.0f) continue;
    p.c0[i] *= scale[i];
    p.c1[i] *= scale[i];
    p.c2[i] *= scale[i];
    p.lum[i] = p.LuminanceAt(i);
  }
}

// The per-pixel variance of a few samples is itself noisy: smooth it with a 5x5 B3 spline
// before it scales the luminance edge-stopping (as SVGF does). The kernel is separable and its
// renormalisation at the border too (the taps inside form a rectangle): rows, then columns.
void SmoothVariance(Planes& p) {
  const int w = p.w, h = p.h;
  std::vector<float> rows(p.n), wrow(static_cast<std::size_t>(w));
  for (int x = 0; x < w; ++x) {
    float wsum = 0;
    for (int d = -2; d <= 2; ++d)
      if (x + d >= 0 && x + d < w) wsum += kKernel[d + 2];
    wrow[static_cast<std::size_t>(x)] = wsum;
  }
  ParallelRows<NoScratch>(h, p.threads, [&](int y, NoScratch&) {
    const float* in = p.var.data() + static_cast<std::size_t>(y) * w;
    float* out = rows.data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      float sum = 0;
      for (int d = -2; d <= 2; ++d)
        if (x + d >= 0 && x + d < w) sum += kKernel[d + 2] * in[x + d];
      out[x] = sum;
    }
  });
  ParallelRows<NoScratch>(h, p.threads, [&](int y, NoScratch&) {
    float wcol = 0;
    for (int d = -2; d <= 2; ++d)
      if (y + d >= 0 && y + d < h) wcol += kKernel[d + 2];
    float* out = p.var.data() + static_cast<std::size_t>(y) * w;
    std::vector<float> sum(static_cast<std::size_t>(w), 0.0f);
    for (int d = -2; d <= 2; ++d) {
      if (y + d < 0 || y + d >= h) continue;
      const float* in = rows.data() + static_cast<std::size_t>(y + d) * w;
      for (int x = 0; x < w; ++x) sum[static_cast<std::size_t>(x)] += kKernel[d + 2] * in[x];
    }
    for (int x = 0; x < w; ++x)
      out[x] = sum[static_cast<std::size_t>(x)] / (wrow[static_cast<std::size_t>(x)] * wcol);
  });
}

// The a-trous levels. For each pixel, the taps in row-major order; a tap offset is applied to
// a whole row at once (accumulators per pixel of the row), so the inner loop is branch-free over
// contiguous planes and vectorizes.
void FilterLevels(Planes& p, const DenoiseConfig& config) {
  const int w = p.w, h = p.h;
  const std::size_t n = p.n;
  const float inv_sigma_a2 = 1.0f / (config.sigma_albedo * config.sigma_albedo);
  std::vector<float> n0(n), n1(n), n2(n), var_next(n), inv_depth(n), inv_lum(n);
  for (int level = 0; level < config.levels; ++level) {
    const int step = 1 << level;
    for (std::size_t i = 0; i < n; ++i) {
      inv_depth[i] = 1.0f / (config.sigma_depth * std::max(p.depth[i], 1e-3f) * step + 1e-6f);
      inv_lum[i] = 1.0f / (config.sigma_luminance * std::sqrt(std::max(0.f, p.var[i])) + 1e-4f);
    }
    ParallelRows<RowSums>(h, p.threads, [&](int y, RowSums& acc) {
      const auto width = static_cast<std::size_t>(w);
      for (auto* v : {&acc.s0, &acc.s1, &acc.s2, &acc.w, &acc.v}) v->assign(width, 0.0f);
      const std::size_t prow = static_cast<std::size_t>(y) * width;
      for (int dy = -2; dy <= 2; ++dy) {
        const int qy = y + dy * step;
        if (qy < 0 || qy >= h) continue;
        const std::size_t qrow = static_cast<std::size_t>(qy) * width;
        for (int dx = -2; dx <= 2; ++dx) {
          const int off = dx * step;
          const int x0 = std::max(0, -off), x1 = std::min(w, w - off);
          const float k = kKernel[dx + 2] * kKernel[dy + 2];
          const std::size_t q = qrow + static_cast<std::size_t>(static_cast<long>(off));
          AccumulateTaps(x0, x1, k, config.sigma_normal, inv_sigma_a2, &p.nx[prow], &p.ny[prow],
                         &p.nz[prow], &p.nx[q], &p.ny[q], &p.nz[q], &p.ax[prow], &p.ay[prow],
                         &p.az[prow], &p.ax[q], &p.ay[q], &p.az[q], &p.depth[prow], &p.depth[q],
                         &p.inst[prow], &p.inst[q], &p.lum[prow], &p.lum[q], &inv_depth[prow],
                         &inv_lum[prow], &p.c0[q], &p.c1[q], &p.c2[q], &p.var[q], acc.s0.data(),
                         acc.s1.data(), acc.s2.data(), acc.w.data(), acc.v.data());
        }
      }
      for (int x = 0; x < w; ++x) {
        const std::size_t i = prow + static_cast<std::size_t>(x);
        const float ws = acc.w[static_cast<std::size_t>(x)];
        n0[i] = ws > 0 ? acc.s0[static_cast<std::size_t>(x)] / ws : p.c0[i];
        n1[i] = ws > 0 ? acc.s1[static_cast<std::size_t>(x)] / ws : p.c1[i];
        n2[i] = ws > 0 ? acc.s2[static_cast<std::size_t>(x)] / ws : p.c2[i];
        var_next[i] = ws > 0 ? acc.v[static_cast<std::size_t>(x)] / (ws * ws) : p.var[i];
      }
    });
    std::swap(p.c0, n0);
    std::swap(p.c1, n1);
    std::swap(p.c2, n2);
    std::swap(p.var, var_next);
    p.UpdateLuminance();
  }
}

// Colour again: the filtered irradiance times the albedo.
Image<float> Remodulate(const Planes& p) {
  Image<float> out(p.w, p.h, 3);
  for (int y = 0; y < p.h; ++y) {
    for (int x = 0; x < p.w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * p.w + x;
      out.at(x, y, 0) = p.c0[i] * std::max(kEps, p.ax[i]);
      out.at(x, y, 1) = p.c1[i] * std::max(kEps, p.ay[i]);
      out.at(x, y, 2) = p.c2[i] * std::max(kEps, p.az[i]);
    }
  }
  return out;
}

}  // namespace

Image<float> Denoise(const RenderResult& r, const DenoiseConfig& config, DenoiseProfile* profile) {
  using Clock = std::chrono::steady_clock;
  auto mark = Clock::now();
  const auto lap = [&](double DenoiseProfile::*field) {
    const auto now = Clock::now();
    if (profile) profile->*field = std::chrono::duration<double>(now - mark).count();
    mark = now;
  };
  const int w = r.color.width();
  if (r.variance.width() != w || r.normal.width() != w || r.depth.width() != w ||
      r.albedo.width() != w || r.instance.width() != w) {
    throw Error("denoise: the render's outputs differ in size");
  }
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  Planes p = Demodulate(r, threads);
  lap(&DenoiseProfile::demodulate_s);
  if (config.firefly_sigmas > 0) ClampFireflies(p, config.firefly_sigmas);
  lap(&DenoiseProfile::firefly_s);
  SmoothVariance(p);
  lap(&DenoiseProfile::variance_s);
  FilterLevels(p, config);
  lap(&DenoiseProfile::atrous_s);
  Image<float> out = Remodulate(p);
  lap(&DenoiseProfile::remodulate_s);
  return out;
}

double Psnr(const Image<float>& a, const Image<float>& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.channels() != b.channels()) {
    throw Error("psnr: images differ in size");
  }
  double se = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = DisplayValue(a.data()[i]) - DisplayValue(b.data()[i]);
    se += d * d;
  }
  const double mse = se / static_cast<double>(a.size());
  return mse > 0 ? 10.0 * std::log10(1.0 / mse) : 99.0;
}

}  // namespace cad2skill::render
