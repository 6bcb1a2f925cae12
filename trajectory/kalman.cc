#include "trajectory/kalman.h"

#include <cmath>

#include <fmt/format.h>
#include <Eigen/Dense>

#include "core/error.h"

namespace cad2skill::trajectory {

Eigen::MatrixXd SmoothConstantVelocity(const std::vector<double>& t, const Eigen::MatrixXd& z,
                                       const KalmanParams& params) {
  const int n = static_cast<int>(z.rows()), dims = static_cast<int>(z.cols());
  if (static_cast<int>(t.size()) != n)
    throw Error(fmt::format("kalman: {} times for {} rows", t.size(), n));
  for (int i = 1; i < n; ++i)
    if (!(t[static_cast<std::size_t>(i)] > t[static_cast<std::size_t>(i - 1)]))
      throw Error(fmt::format("kalman: times must increase (row {})", i));
  int first = -1;
  for (int i = 0; i < n && first < 0; ++i)
    if (z.row(i).allFinite()) first = i;
  if (first < 0) throw Error("kalman: no measured row");
  const double q = params.process_accel_mps2 * params.process_accel_mps2;
  const double r = params.measurement_sigma_m * params.measurement_sigma_m;
  Eigen::MatrixXd out(n, dims);
  using M2 = Eigen::Matrix2d;
  using V2 = Eigen::Vector2d;
  for (int d = 0; d < dims; ++d) {
    std::vector<V2> xf(static_cast<std::size_t>(n)), xp(static_cast<std::size_t>(n));
    std::vector<M2> pf(static_cast<std::size_t>(n)), pp(static_cast<std::size_t>(n));
    std::vector<M2> f_of(static_cast<std::size_t>(n), M2::Identity());
    V2 x(z(first, d), 0.0);
    M2 p = M2::Zero();
    p(0, 0) = r;
    p(1, 1) = 1.0;  // 1 m/s a priori
    for (int i = 0; i < n; ++i) {
      const auto si = static_cast<std::size_t>(i);
      const double dt = i == 0 ? 0.0 : t[si] - t[si - 1];
      M2 f = M2::Identity();
      f(0, 1) = dt;
      M2 qm;
      qm << dt * dt * dt * dt / 4, dt * dt * dt / 2, dt * dt * dt / 2, dt * dt;
      x = f * x;
      p = f * p * f.transpose() + q * qm;
      f_of[si] = f;
      xp[si] = x;
      pp[si] = p;
      if (std::isfinite(z(i, d))) {
        const double s = p(0, 0) + r;
        const V2 k = p.col(0) / s;
        x += k * (z(i, d) - x(0));
        p = (M2::Identity() - k * Eigen::RowVector2d(1, 0)) * p;
      }
      xf[si] = x;
      pf[si] = p;
    }
    // Rauch-Tung-Striebel, backwards.
    V2 xs = xf.back();
    out(n - 1, d) = xs(0);
    for (int i = n - 2; i >= 0; --i) {
      const auto si = static_cast<std::size_t>(i);
      const M2& f = f_of[si + 1];
      const M2 c = pf[si] * f.transpose() * pp[si + 1].inverse();
      xs = xf[si] + c * (xs - xp[si + 1]);
      out(i, d) = xs(0);
    }
  }
  return out;
}

}  // namespace cad2skill::trajectory
