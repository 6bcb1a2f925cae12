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
// the loop (it is branch-free; see render/CMakeLists.txt for -fno-trapping-math).
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void AccumulateTaps(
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

}  // namespace

Image<float> Denoise(const RenderResult& r, const DenoiseConfig& config, DenoiseProfile* profile) {
  using Clock = std::chrono::steady_clock;
  auto mark = Clock::now();
  const auto lap = [&](double DenoiseProfile::*field) {
    const auto now = Clock::now();
    if (profile) profile->*field = std::chrono::duration<double>(now - mark).count();
    mark = now;
  };
  const int w = r.color.width(), h = r.color.height();
  if (r.variance.width() != w || r.normal.width() != w || r.depth.width() != w ||
      r.albedo.width() != w || r.instance.width() != w) {
    throw Error("denoise: the render's outputs differ in size");
  }
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  constexpr float kEps = 1e-3f;
  const Image<float>& albedo = r.sample_albedo.empty() ? r.albedo : r.sample_albedo;

  // Planes (one float per pixel each), so that a row of taps is a run of contiguous values.
  std::vector<float> nx(n), ny(n), nz(n), ax(n), ay(n), az(n), depth(n), inst(n);
  std::vector<float> c0(n), c1(n), c2(n), lum(n), var(n);
  // Demodulate: filter irradiance-like values so that texture detail is kept.
  ParallelRows<NoScratch>(h, threads, [&](int y, NoScratch&) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      nx[i] = r.normal.at(x, y, 0);
      ny[i] = r.normal.at(x, y, 1);
      nz[i] = r.normal.at(x, y, 2);
      ax[i] = albedo.at(x, y, 0);
      ay[i] = albedo.at(x, y, 1);
      az[i] = albedo.at(x, y, 2);
      depth[i] = r.depth.at(x, y);
      inst[i] = static_cast<float>(r.instance.at(x, y));  // exact: ids are 16-bit
      c0[i] = r.color.at(x, y, 0) / std::max(kEps, ax[i]);
      c1[i] = r.color.at(x, y, 1) / std::max(kEps, ay[i]);
      c2[i] = r.color.at(x, y, 2) / std::max(kEps, az[i]);
      const float a = std::max(kEps, Luminance(Eigen::Vector3f(ax[i], ay[i], az[i])));
      var[i] = r.variance.at(x, y) / (a * a);
    }
  });
  const auto luminance = [&](std::size_t i) {
    return Luminance(Eigen::Vector3f(c0[i], c1[i], c2[i]));
  };
  for (std::size_t i = 0; i < n; ++i) lum[i] = luminance(i);
  lap(&DenoiseProfile::demodulate_s);

  // Fireflies: a pixel far brighter than all of its 3x3 neighbours (beyond their mean plus
  // `firefly_sigmas` standard deviations) is scaled down to that bound before filtering; at low
  // sample counts these outliers would otherwise survive the luminance edge-stopping.
  if (config.firefly_sigmas > 0) {
    std::vector<float> scale(n, 1.0f);
    ParallelRows<NoScratch>(h, threads, [&](int y, NoScratch&) {
      for (int x = 0; x < w; ++x) {
        float sum = 0, sum2 = 0;
        int count = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if ((dx == 0 && dy == 0) || qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const float l = lum[static_cast<std::size_t>(qy) * w + qx];
            sum += l;
            sum2 += l * l;
            ++count;
          }
        }
        const float mean = sum / count;
        const float sd = std::sqrt(std::max(0.f, sum2 / count - mean * mean));
        const float bound = mean + config.firefly_sigmas * sd + 1e-3f;
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        if (lum[i] > bound) scale[i] = bound / lum[i];
      }
    });
    for (std::size_t i = 0; i < n; ++i) {
      if (scale[i] == 1.0f) continue;
      c0[i] *= scale[i];
      c1[i] *= scale[i];
      c2[i] *= scale[i];
      lum[i] = luminance(i);
    }
  }
  lap(&DenoiseProfile::firefly_s);

  // The per-pixel variance of a few samples is itself noisy: smooth it with a 5x5 B3 spline
  // before it scales the luminance edge-stopping (as SVGF does). The kernel is separable and
  // its renormalisation at the border too (the taps inside form a rectangle): rows, then columns.
  static const float kKernel[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};
  {
    std::vector<float> rows(n), wrow(static_cast<std::size_t>(w));
    for (int x = 0; x < w; ++x) {
      float wsum = 0;
      for (int d = -2; d <= 2; ++d)
        if (x + d >= 0 && x + d < w) wsum += kKernel[d + 2];
      wrow[static_cast<std::size_t>(x)] = wsum;
    }
    ParallelRows<NoScratch>(h, threads, [&](int y, NoScratch&) {
      const float* in = var.data() + static_cast<std::size_t>(y) * w;
      float* out = rows.data() + static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        float sum = 0;
        for (int d = -2; d <= 2; ++d)
          if (x + d >= 0 && x + d < w) sum += kKernel[d + 2] * in[x + d];
        out[x] = sum;
      }
    });
    ParallelRows<NoScratch>(h, threads, [&](int y, NoScratch&) {
      float wcol = 0;
      for (int d = -2; d <= 2; ++d)
        if (y + d >= 0 && y + d < h) wcol += kKernel[d + 2];
      float* out = var.data() + static_cast<std::size_t>(y) * w;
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
  lap(&DenoiseProfile::variance_s);

  // The a-trous levels. For each pixel, the taps in row-major order as before; here a tap offset
  // is applied to a whole row at once (accumulators per pixel of the row), so the inner loop is
  // branch-free over contiguous planes and vectorizes.
  const float inv_sigma_a2 = 1.0f / (config.sigma_albedo * config.sigma_albedo);
  std::vector<float> n0(n), n1(n), n2(n), var_next(n), inv_depth(n), inv_lum(n);
  for (int level = 0; level < config.levels; ++level) {
    const int step = 1 << level;
    for (std::size_t i = 0; i < n; ++i) {
      inv_depth[i] = 1.0f / (config.sigma_depth * std::max(depth[i], 1e-3f) * step + 1e-6f);
      inv_lum[i] = 1.0f / (config.sigma_luminance * std::sqrt(std::max(0.f, var[i])) + 1e-4f);
    }
    ParallelRows<RowSums>(h, threads, [&](int y, RowSums& acc) {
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
          AccumulateTaps(x0, x1, k, config.sigma_normal, inv_sigma_a2, &nx[prow], &ny[prow],
                         &nz[prow], &nx[q], &ny[q], &nz[q], &ax[prow], &ay[prow], &az[prow], &ax[q],
                         &ay[q], &az[q], &depth[prow], &depth[q], &inst[prow], &inst[q], &lum[prow],
                         &lum[q], &inv_depth[prow], &inv_lum[prow], &c0[q], &c1[q], &c2[q], &var[q],
                         acc.s0.data(), acc.s1.data(), acc.s2.data(), acc.w.data(), acc.v.data());
        }
      }
      for (int x = 0; x < w; ++x) {
        const std::size_t p = prow + static_cast<std::size_t>(x);
        const float ws = acc.w[static_cast<std::size_t>(x)];
        n0[p] = ws > 0 ? acc.s0[static_cast<std::size_t>(x)] / ws : c0[p];
        n1[p] = ws > 0 ? acc.s1[static_cast<std::size_t>(x)] / ws : c1[p];
        n2[p] = ws > 0 ? acc.s2[static_cast<std::size_t>(x)] / ws : c2[p];
        var_next[p] = ws > 0 ? acc.v[static_cast<std::size_t>(x)] / (ws * ws) : var[p];
      }
    });
    std::swap(c0, n0);
    std::swap(c1, n1);
    std::swap(c2, n2);
    std::swap(var, var_next);
    for (std::size_t i = 0; i < n; ++i) lum[i] = luminance(i);
  }
  lap(&DenoiseProfile::atrous_s);

  Image<float> out(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      out.at(x, y, 0) = c0[i] * std::max(kEps, ax[i]);
      out.at(x, y, 1) = c1[i] * std::max(kEps, ay[i]);
      out.at(x, y, 2) = c2[i] * std::max(kEps, az[i]);
    }
  }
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
