#include "trajectory/table_plane.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/rng.h"

namespace cad2skill::trajectory {

Image<float> MedianDepth(const std::vector<Image<float>>& depth_m) {
  if (depth_m.empty()) return {};
  const int w = depth_m[0].width(), h = depth_m[0].height();
  for (const auto& d : depth_m)
    if (d.width() != w || d.height() != h)
      throw Error(
          fmt::format("median depth: a {}x{} frame among {}x{} ones", d.width(), d.height(), w, h));
  Image<float> out(w, h, 1, 0.0f);
  std::vector<float> v;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      v.clear();
      for (const auto& d : depth_m) {
        const float z = d.at(x, y);
        if (std::isfinite(z) && z > 0) v.push_back(z);
      }
      if (2 * v.size() < depth_m.size() || v.empty()) continue;
      const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
      std::nth_element(v.begin(), mid, v.end());
      out.at(x, y) = *mid;
    }
  return out;
}

namespace {

struct Plane {
  Eigen::Vector3d n;  // unit
  double d = 0;       // n . p + d = 0
};

int CountInliers(const std::vector<Eigen::Vector3d>& p, const Plane& pl, double tol) {
  int k = 0;
  for (const auto& q : p) k += std::abs(pl.n.dot(q) + pl.d) <= tol;
  return k;
}

// Least squares (the smallest principal direction) over the points within tol of `pl`.
Plane Refine(const std::vector<Eigen::Vector3d>& p, const Plane& pl, double tol) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int k = 0;
  for (const auto& q : p)
    if (std::abs(pl.n.dot(q) + pl.d) <= tol) {
      mean += q;
      ++k;
    }
  if (k < 3) return pl;
  mean /= k;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : p)
    if (std::abs(pl.n.dot(q) + pl.d) <= tol) cov += (q - mean) * (q - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Plane out;
  out.n = es.eigenvectors().col(0).normalized();  // eigenvalues ascending
  out.d = -out.n.dot(mean);
  return out;
}

}  // namespace

TablePlane FitTablePlane(const Image<float>& depth, const CameraIntrinsics& camera,
                         const PlaneFitOptions& o, const std::string& what) {
  const int w = depth.width(), h = depth.height();
  int valid = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) valid += std::isfinite(depth.at(x, y)) && depth.at(x, y) > 0;
  if (valid < 100)
    throw Error(fmt::format(
        "{}: {} pixel(s) with depth in the hand-free frames; the table plane needs at least 100",
        what, valid));
  const int stride = std::max(
      1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(valid) / o.max_points))));
  std::vector<Eigen::Vector3d> p;
  for (int y = stride / 2; y < h; y += stride)
    for (int x = stride / 2; x < w; x += stride) {
      const float z = depth.at(x, y);
      if (std::isfinite(z) && z > 0) p.push_back(camera.Unproject(x, y, z));
    }
  if (p.size() < 3) throw Error(fmt::format("{}: too few depth points for a plane", what));
  Rng rng(o.seed);
  Plane best;
  int best_count = -1;
  const auto n = static_cast<std::int64_t>(p.size());
  for (int it = 0; it < o.iterations; ++it) {
    const auto& a = p[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    const auto& b = p[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    const auto& c = p[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    const Eigen::Vector3d cr = (b - a).cross(c - a);
    if (cr.norm() < 1e-9) continue;
    Plane pl{cr.normalized(), 0};
    pl.d = -pl.n.dot(a);
    const int k = CountInliers(p, pl, o.inlier_m);
    if (k > best_count) {
      best_count = k;
      best = pl;
    }
  }
  if (best_count < 0) throw Error(fmt::format("{}: the depth points are collinear", what));
  for (int r = 0; r < 3; ++r) best = Refine(p, best, o.inlier_m);
  TablePlane t;
  t.points = static_cast<int>(p.size());
  t.inliers = CountInliers(p, best, o.inlier_m);
  if (t.inliers < o.min_inlier_fraction * t.points)
    throw Error(fmt::format(
        "{}: no table plane in the hand-free frames' depth: the best plane holds {} of {} "
        "points ({:.0f}%, at least {:.0f}% needed)",
        what, t.inliers, t.points, 100.0 * t.inliers / t.points, 100 * o.min_inlier_fraction));
  // Toward the camera: the camera centre (the origin) on the positive side.
  if (best.d < 0) {
    best.n = -best.n;
    best.d = -best.d;
  }
  t.normal = best.n;
  t.distance_m = best.d;
  double ss = 0;
  for (const auto& q : p) {
    const double e = best.n.dot(q) + best.d;
    if (std::abs(e) <= o.inlier_m) ss += e * e;
  }
  t.rms_m = std::sqrt(ss / std::max(1, t.inliers));
  return t;
}

}  // namespace cad2skill::trajectory
