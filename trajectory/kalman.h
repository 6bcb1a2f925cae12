// A constant-velocity Kalman filter with a Rauch-Tung-Striebel smoother, per axis: state
// (position, velocity), white-acceleration process noise, position measurements.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace cad2skill::trajectory {

struct KalmanParams {
  double process_accel_mps2 = 2.0;     // standard deviation of the unmodelled acceleration
  double measurement_sigma_m = 0.005;  // of a position measurement
};

// Smoothed positions (rows as `z`) at strictly increasing times `t`. Rows of `z` holding NaN are
// not measured there (the filter predicts through them). Throws Error when no row is measured or
// the times do not increase.
Eigen::MatrixXd SmoothConstantVelocity(const std::vector<double>& t, const Eigen::MatrixXd& z,
                                       const KalmanParams& params);

}  // namespace cad2skill::trajectory
