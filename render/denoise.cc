#include "render/denoise.h"

#include <cmath>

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
  // Demodulate: filter irradiance-like values so that texture detail is kept.
  Image<float> cur(w, h, 3), next(w, h, 3);
  Image<float> var(w, h, 1), var_next(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        cur.at(x, y, c) = r.color.at(x, y, c) / std::max(kEps, r.albedo.at(x, y, c));
      }
      const float a =
          std::max(kEps, Luminance(Eigen::Vector3f(r.albedo.at(x, y, 0), r.albedo.at(x, y, 1),
                                                   r.albedo.at(x, y, 2))));
      var.at(x, y) = r.variance.at(x, y) / (a * a);
    }
  }
  static const float kKernel[5] = {1.f / 16, 1.f / 4, 3.f / 8, 1.f / 4, 1.f / 16};
  for (int level = 0; level < config.levels; ++level) {
    const int step = 1 << level;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3f np(r.normal.at(x, y, 0), r.normal.at(x, y, 1), r.normal.at(x, y, 2));
        const Eigen::Vector3f ap(r.albedo.at(x, y, 0), r.albedo.at(x, y, 1), r.albedo.at(x, y, 2));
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
            const float wn = std::pow(std::max(0.f, np.dot(nq)), config.sigma_normal);
            const float zq = r.depth.at(qx, qy);
            const float wz = std::exp(-std::abs(zp - zq) /
                                      (config.sigma_depth * std::max(zp, 1e-3f) * step + 1e-6f));
            const Eigen::Vector3f aq(r.albedo.at(qx, qy, 0), r.albedo.at(qx, qy, 1),
                                     r.albedo.at(qx, qy, 2));
            const float wa =
                std::exp(-(ap - aq).squaredNorm() / (config.sigma_albedo * config.sigma_albedo));
            const Eigen::Vector3f cq(cur.at(qx, qy, 0), cur.at(qx, qy, 1), cur.at(qx, qy, 2));
            const float wl = std::exp(-std::abs(lp - Luminance(cq)) / sigma_l);
            const float wt = k * wn * wz * wa * wl;
            sum += wt * cq;
            wsum += wt;
            vsum += wt * wt * var.at(qx, qy);
          }
        }
        for (int c = 0; c < 3; ++c) next.at(x, y, c) = wsum > 0 ? sum[c] / wsum : cur.at(x, y, c);
        var_next.at(x, y) = wsum > 0 ? vsum / (wsum * wsum) : var.at(x, y);
      }
    }
    std::swap(cur, next);
    std::swap(var, var_next);
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        cur.at(x, y, c) *= std::max(kEps, r.albedo.at(x, y, c));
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
