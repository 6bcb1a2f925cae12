#include "render/denoise.h"

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "render/image_io.h"

namespace cad2skill::render {

Image<float> Denoise(const RenderResult& r, const DenoiseConfig& config) {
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
