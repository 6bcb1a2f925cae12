// Discrete dynamic movement primitives with the conventions of Fabisch's movement_primitives
// (0.9.1; what the paper used), so that a user porting from Python gets its numbers:
// - phase z(t) = b^(t / int_dt), b = 1 - alpha_z int_dt / tau, alpha_z = (1 - 0.01^(1/N)) N with
//   N = floor(tau / int_dt) (the library's canonical_system_alpha and phase; z(tau) = 0.01);
// - N Gaussian basis functions in z, centres z(i tau / (N - 1)), widths -ln(0.8) / (c_{i+1} -
//   c_i)^2 (the last repeating the previous); forcing f(z) = z sum(w_i psi_i) / sum(psi_i);
// - transformation system tau^2 y'' = alpha_y (beta_y (g - y) - tau y') + f(z);
// - fitting: velocities np.gradient(y) / np.gradient(t) with the last set to 0 (the library's
//   allow_final_velocity=False), accelerations the same gradient of those with the last set to
//   0, forcing targets from those, weights by ridge regression per dimension;
// - rollouts on the grid t_i = i dt, i < ceil((T + dt) / dt) (numpy's arange(0, T + dt, dt)),
//   from rest; each RK4 step from t_{k-1} to t_k evaluates the phase at t_k, t_k + h/2 and
//   t_k + h, as the library's dmp_step_rk4 does (or textbook RK4, by option).
// Positions in metres, time in seconds. docs/imitation.md, "DMPs".
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace cad2skill::dmp {

enum class Integrator {
  kMovementPrimitives,  // the library's RK4: phase one step later (the default)
  kRk4Textbook,         // phase at t_{k-1}, t_{k-1} + h/2, t_k
};

// "movement_primitives" or "rk4-textbook"; throws UsageError naming the value otherwise.
Integrator ParseIntegrator(const std::string& name);
std::string IntegratorName(Integrator integrator);

struct DmpParams {
  int basis = 20;
  double alpha_y = 25.0;
  double beta_y = 6.25;
  double ridge = 0.0;     // lambda: 0 and 0.1 in the paper
  double int_dt = 0.001;  // the library's phase resolution (its int_dt)
  Integrator integrator = Integrator::kMovementPrimitives;
  bool allow_final_velocity = false;  // keep the demonstration's last velocity in the fit
};

// Largest counts a DMP accepts: a typo must not allocate gigabytes.
inline constexpr int kMaxBasis = 1000;
inline constexpr long kMaxSamples = 10'000'000;

class Dmp {
 public:
  // Learns from a demonstration: `t` strictly increasing (at least 3 samples; shifted to start
  // at 0), `y` one row per sample. tau is the demonstration's duration. Throws Error on bad
  // input (naming the sample).
  static Dmp Fit(const std::vector<double>& t, const Eigen::MatrixXd& y, const DmpParams& params);

  // Integrates from `start` to `goal`, starting at rest, on the grid TimeGrid(run_time, dt).
  // `execution_time` scales the movement in time (tau; default: the demonstration's), and
  // `run_time` is how long to integrate (default: execution_time; longer keeps converging).
  // One row per grid time.
  Eigen::MatrixXd Rollout(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, double dt,
                          double execution_time = -1, double run_time = -1) const;
  // Reproduction: the demonstration's own start and goal.
  Eigen::MatrixXd Reproduce(double dt) const { return Rollout(start_, goal_, dt); }

  // The demonstration's velocities and accelerations as the fit takes them (movement_primitives'
  // determine_forces): np.gradient(y) / np.gradient(t) per dimension, the last velocity 0 unless
  // `allow_final_velocity`, then the same of the velocities with the last acceleration 0.
  static void DemoDerivatives(const std::vector<double>& t, const Eigen::MatrixXd& y,
                              bool allow_final_velocity, Eigen::MatrixXd& velocity,
                              Eigen::MatrixXd& acceleration);

  // numpy's arange(0, run_time + dt, dt): t_i = i dt for i < ceil((run_time + dt) / dt), so the
  // last time can lie up to dt past run_time.
  static std::vector<double> TimeGrid(double run_time, double dt);

  // The library's canonical alpha_z for a duration, and the phase at time t of that duration.
  static double CanonicalAlpha(double execution_time, double int_dt);
  static double Phase(double t, double alpha_z, double execution_time, double int_dt);

  double tau() const { return tau_; }
  double alpha_z() const { return CanonicalAlpha(tau_, params_.int_dt); }
  int dims() const { return static_cast<int>(start_.size()); }
  const Eigen::VectorXd& start() const { return start_; }
  const Eigen::VectorXd& goal() const { return goal_; }
  const Eigen::MatrixXd& weights() const { return weights_; }  // dims x basis
  const Eigen::VectorXd& centers() const { return centers_; }
  const Eigen::VectorXd& widths() const { return widths_; }
  const DmpParams& params() const { return params_; }

  // Forcing term at phase z, one value per dimension (basis of the demonstration's tau).
  Eigen::VectorXd Forcing(double z) const;

  // JSON object {type, tau, alpha_y, beta_y, alpha_z, int_dt, integrator, ridge, centers,
  // widths, weights, start, goal}.
  std::string ToJson() const;
  // Throws Error naming `source` and the key.
  static Dmp FromJson(const std::string& text, const std::string& source);

 private:
  DmpParams params_;
  double tau_ = 1;
  Eigen::VectorXd centers_, widths_;
  Eigen::MatrixXd weights_;
  Eigen::VectorXd start_, goal_;
};

}  // namespace cad2skill::dmp
