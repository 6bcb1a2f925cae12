// Discrete dynamic movement primitives as in Fabisch's movement_primitives (what the paper used):
// canonical phase z = exp(-alpha_z t / tau) with alpha_z = -ln 0.01, N Gaussian basis functions
// in z (centres exp(-alpha_z i / (N - 1)), widths -ln(0.8) / (c_{i+1} - c_i)^2, the last
// repeating the previous), forcing term f(z) = z sum(w_i psi_i) / sum(psi_i), transformation
// system tau^2 y'' = alpha_y (beta_y (g - y) - tau y') + f(z). Weights by ridge regression per
// dimension; rollouts by RK4. Positions in metres, time in seconds.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace cad2skill::dmp {

struct DmpParams {
  int basis = 20;
  double alpha_y = 25.0;
  double beta_y = 6.25;
  double ridge = 0.0;  // lambda: 0 and 0.1 in the paper
};

class Dmp {
 public:
  // Learns from a demonstration: `t` strictly increasing (at least 3 samples), `y` one row per
  // sample. tau is the demonstration's duration. Throws Error on bad input (naming the sample).
  static Dmp Fit(const std::vector<double>& t, const Eigen::MatrixXd& y, const DmpParams& params);

  // Integrates (RK4, `dt` steps) from `start` to `goal` for `duration` (default tau), starting
  // at rest. One row per sample, times 0, dt, ..., duration.
  Eigen::MatrixXd Rollout(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, double dt,
                          double duration = -1) const;
  // Reproduction: the demonstration's own start and goal.
  Eigen::MatrixXd Reproduce(double dt) const { return Rollout(start_, goal_, dt); }

  double tau() const { return tau_; }
  int dims() const { return static_cast<int>(start_.size()); }
  const Eigen::VectorXd& start() const { return start_; }
  const Eigen::VectorXd& goal() const { return goal_; }
  const Eigen::MatrixXd& weights() const { return weights_; }  // dims x basis
  const DmpParams& params() const { return params_; }

  // Forcing term at phase z, one value per dimension.
  Eigen::VectorXd Forcing(double z) const;
  static double AlphaZ();

  // JSON object {tau, alpha_y, beta_y, alpha_z, ridge, centers, widths, weights, start, goal}.
  std::string ToJson() const;
  // Throws Error naming `source` and the key.
  static Dmp FromJson(const std::string& text, const std::string& source);

 private:
  DmpParams params_;
  double tau_ = 1;
  Eigen::VectorXd centers_, widths_;
  Eigen::MatrixXd weights_;
  Eigen::VectorXd start_, goal_;
  void MakeBasis();
};

}  // namespace cad2skill::dmp
