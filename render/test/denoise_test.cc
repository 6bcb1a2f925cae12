// The denoiser against a plain scalar implementation of the same filter (the one it replaced:
// per pixel, the 25 taps in row-major order with std::log and std::exp): the vectorized kernel's
// approximations (exp and log to about 1e-7) and its order of work must not change the image.
#include <atomic>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "render/bsdf.h"
#include "render/denoise.h"

namespace cad2skill::render {
namespace {

Image<float> ReferenceDenoise(const RenderResult& r, const DenoiseConfig& config) {
  const int w = r.color.width(), h = r.color.height();
  if (r.variance.width() != w || r.normal.width() != w || r.depth.width() != w ||
      r.albedo.width() != w || r.instance.width() != w) {
    throw Error("denoise: the render's outputs differ in size");
  }
  constexpr float kEps = 1e-3f;
  const Image<float>& albedo = r.sample_albedo.empty() ? r.albedo : r.sample_albedo;
  // Demodulate: filter irradiance-like values so that texture detail is kept.
  Image<float> cur(w, h, 3), next(w, h, 3);
  Image<float> var(w, h, 1), var_next(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        cur.at(x, y, c) = r.color.at(x, y, c) / std::max(kEps, albedo.at(x, y, c));
      }
      const float a = std::max(
          kEps,
          Luminance(Eigen::Vector3f(albedo.at(x, y, 0), albedo.at(x, y, 1), albedo.at(x, y, 2))));
      var.at(x, y) = r.variance.at(x, y) / (a * a);
    }
  }
  const float inv_sigma_a2 = 1.0f / (config.sigma_albedo * config.sigma_albedo);
  // Fireflies: a pixel far brighter than all of its 3x3 neighbours (beyond their mean plus
  // `firefly_sigmas` standard deviations) is scaled down to that bound before filtering; at low
  // sample counts these outliers would otherwise survive the luminance edge-stopping.
  if (config.firefly_sigmas > 0) {
    Image<float> clamped = cur;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        float sum = 0, sum2 = 0;
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if ((dx == 0 && dy == 0) || qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const float l =
                Luminance(Eigen::Vector3f(cur.at(qx, qy, 0), cur.at(qx, qy, 1), cur.at(qx, qy, 2)));
            sum += l;
            sum2 += l * l;
            ++n;
          }
        }
        const float mean = sum / n;
        const float sd = std::sqrt(std::max(0.f, sum2 / n - mean * mean));
        const float bound = mean + config.firefly_sigmas * sd + 1e-3f;
        const float l =
            Luminance(Eigen::Vector3f(cur.at(x, y, 0), cur.at(x, y, 1), cur.at(x, y, 2)));
        if (l > bound) {
          for (int c = 0; c < 3; ++c) clamped.at(x, y, c) = cur.at(x, y, c) * bound / l;
        }
      }
    }
    cur = std::move(clamped);
  }
  // The per-pixel variance of a few samples is itself noisy: smooth it with a 5x5 B3 spline
  // before it scales the luminance edge-stopping (as SVGF does).
  {
    Image<float> smoothed(w, h, 1, 0.f);
    static const float kG[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        float sum = 0, wsum = 0;
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const float k = kG[dx + 2] * kG[dy + 2];
            sum += k * var.at(qx, qy);
            wsum += k;
          }
        }
        smoothed.at(x, y) = sum / wsum;
      }
    }
    var = std::move(smoothed);
  }
  static const float kKernel[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int level = 0; level < config.levels; ++level) {
    const int step = 1 << level;
    // Rows are independent within a level: split them over the cores.
    std::atomic<int> next_row{0};
    const auto rows = [&] {
      for (int y = next_row++; y < h; y = next_row++) {
        for (int x = 0; x < w; ++x) {
          const Eigen::Vector3f np(r.normal.at(x, y, 0), r.normal.at(x, y, 1),
                                   r.normal.at(x, y, 2));
          const Eigen::Vector3f ap(albedo.at(x, y, 0), albedo.at(x, y, 1), albedo.at(x, y, 2));
          const float zp = r.depth.at(x, y);
          const auto idp = r.instance.at(x, y);
          const float lp =
              Luminance(Eigen::Vector3f(cur.at(x, y, 0), cur.at(x, y, 1), cur.at(x, y, 2)));
          const float sigma_l =
              config.sigma_luminance * std::sqrt(std::max(0.f, var.at(x, y))) + 1e-4f;
          Eigen::Vector3f sum = Eigen::Vector3f::Zero();
          float wsum = 0, vsum = 0;
          for (int dy = -2; dy <= 2; ++dy) {
            const int qy = y + dy * step;
            if (qy < 0 || qy >= h) continue;
            for (int dx = -2; dx <= 2; ++dx) {
              const int qx = x + dx * step;
              if (qx < 0 || qx >= w) continue;
              const float k = kKernel[dx + 2] * kKernel[dy + 2];
              if (r.instance.at(qx, qy) != idp) continue;
              const Eigen::Vector3f nq(r.normal.at(qx, qy, 0), r.normal.at(qx, qy, 1),
                                       r.normal.at(qx, qy, 2));
              const float cos_n = np.dot(nq);
              if (cos_n <= 0) continue;
              const float zq = r.depth.at(qx, qy);
              const Eigen::Vector3f aq(albedo.at(qx, qy, 0), albedo.at(qx, qy, 1),
                                       albedo.at(qx, qy, 2));
              const Eigen::Vector3f cq(cur.at(qx, qy, 0), cur.at(qx, qy, 1), cur.at(qx, qy, 2));
              // All edge-stopping weights in one exponential: normal^sigma_n, depth, albedo and
              // luminance.
              const float exponent =
                  config.sigma_normal * std::log(cos_n) -
                  std::abs(zp - zq) / (config.sigma_depth * std::max(zp, 1e-3f) * step + 1e-6f) -
                  (ap - aq).squaredNorm() * inv_sigma_a2 - std::abs(lp - Luminance(cq)) / sigma_l;
              const float wt = k * std::exp(exponent);
              sum += wt * cq;
              wsum += wt;
              vsum += wt * wt * var.at(qx, qy);
            }
          }
          for (int c = 0; c < 3; ++c) next.at(x, y, c) = wsum > 0 ? sum[c] / wsum : cur.at(x, y, c);
          var_next.at(x, y) = wsum > 0 ? vsum / (wsum * wsum) : var.at(x, y);
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(rows);
    rows();
    for (auto& t : pool) t.join();
    std::swap(cur, next);
    std::swap(var, var_next);
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        cur.at(x, y, c) *= std::max(kEps, albedo.at(x, y, c));
      }
    }
  }
  return cur;
}

// A noisy render of two instances on a background, with random normals near two facing
// directions, depths, albedos and variances: every edge-stopping term is exercised.
RenderResult SyntheticRender(int w, int h, std::uint64_t seed) {
  RenderResult r;
  r.color = Image<float>(w, h, 3);
  r.variance = Image<float>(w, h, 1);
  r.depth = Image<float>(w, h, 1);
  r.instance = Image<std::uint16_t>(w, h, 1);
  r.normal = Image<float>(w, h, 3);
  r.albedo = Image<float>(w, h, 3);
  Rng rng(seed);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int id = x < w / 3 ? 0 : (y < h / 2 ? 1 : 2);
      r.instance.at(x, y) = static_cast<std::uint16_t>(id);
      Eigen::Vector3f n(static_cast<float>(rng.Uniform(-0.2, 0.2)),
                        static_cast<float>(rng.Uniform(-0.2, 0.2)), id == 2 ? -1.0f : 1.0f);
      if (x == 5 && y == 5) n = Eigen::Vector3f::Zero();  // a pixel with no surface
      if (n.norm() > 0) n.normalize();
      for (int c = 0; c < 3; ++c) {
        r.normal.at(x, y, c) = n[c];
        r.albedo.at(x, y, c) = static_cast<float>(id == 0 ? 0.5 : rng.Uniform(0.1, 0.9));
        r.color.at(x, y, c) = static_cast<float>(rng.Uniform(0.0, 1.0) * (1 + id));
      }
      if (x == 9 && y == 7) r.color.at(x, y, 1) = 40.0f;  // a firefly
      r.depth.at(x, y) = static_cast<float>(1.0 + 0.3 * id + rng.Uniform(0.0, 0.01));
      r.variance.at(x, y) = static_cast<float>(rng.Uniform(0.0, 0.05));
    }
  }
  return r;
}

TEST(Denoise, EqualsTheScalarFilterItReplaced) {
  for (const auto& [w, h] : {std::pair{37, 23}, std::pair{64, 48}}) {
    const RenderResult r = SyntheticRender(w, h, static_cast<std::uint64_t>(w));
    DenoiseConfig config;
    const Image<float> got = Denoise(r, config);
    const Image<float> want = ReferenceDenoise(r, config);
    ASSERT_EQ(got.size(), want.size());
    double max_rel = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
      max_rel = std::max(max_rel, std::abs(double(got.data()[i]) - want.data()[i]) /
                                      std::max(1e-3, std::abs(double(want.data()[i]))));
    EXPECT_LT(max_rel, 1e-4) << w << "x" << h;
    // The pixel with no surface has no tap, itself included: it keeps its colour.
    for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(got.at(5, 5, c), want.at(5, 5, c));
  }
}

}  // namespace
}  // namespace cad2skill::render
