#include "dmp/dmp.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace cad2skill::dmp {

Integrator ParseIntegrator(const std::string& name) {
  if (name == "movement_primitives") return Integrator::kMovementPrimitives;
  if (name == "rk4-textbook") return Integrator::kRk4Textbook;
  throw UsageError(fmt::format(
      "unknown DMP integrator '{}': movement_primitives (the default) or rk4-textbook", name));
}

std::string IntegratorName(Integrator integrator) {
  return integrator == Integrator::kRk4Textbook ? "rk4-textbook" : "movement_primitives";
}

double Dmp::CanonicalAlpha(double execution_time, double int_dt) {
  // movement_primitives' canonical_system_alpha(0.01, execution_time, 0, int_dt).
  const auto steps = static_cast<long>(execution_time / int_dt);  // Python's int(): truncation
  if (steps < 1)
    throw Error(fmt::format("dmp: a duration of {} s is under the phase resolution of {} s",
                            execution_time, int_dt));
  const double n = static_cast<double>(steps);
  return (1.0 - std::pow(0.01, 1.0 / n)) * n;
}

double Dmp::Phase(double t, double alpha_z, double execution_time, double int_dt) {
  const double b = std::max(1.0 - alpha_z * int_dt / execution_time, 1e-10);
  return std::pow(b, t / int_dt);
}

namespace {

// The library's _init_rbfs: centres at the phase of equally spaced times, widths so that each
// Gaussian has value 0.8 at the next centre.
void MakeBasis(int n, double execution_time, double int_dt, Eigen::VectorXd& centers,
               Eigen::VectorXd& widths) {
  const double alpha = Dmp::CanonicalAlpha(execution_time, int_dt);
  const double log_overlap = -std::log(0.8);
  centers.resize(n);
  widths.resize(n);
  const double step = execution_time / (n - 1);
  centers[0] = Dmp::Phase(0.0, alpha, execution_time, int_dt);
  for (int i = 1; i < n; ++i) {
    centers[i] = Dmp::Phase(i * step, alpha, execution_time, int_dt);
    const double d = centers[i] - centers[i - 1];
    widths[i - 1] = log_overlap / (d * d);
  }
  widths[n - 1] = widths[n - 2];
}

// Normalised activations psi_i(z) / sum psi(z).
Eigen::VectorXd Activations(double z, const Eigen::VectorXd& c, const Eigen::VectorXd& h) {
  Eigen::VectorXd psi = (-(h.array() * (z - c.array()).square())).exp();
  const double sum = psi.sum();
  if (!(sum > 1e-300)) return Eigen::VectorXd::Zero(c.size());
  return psi / sum;
}

// numpy.gradient with unit spacing: central differences inside, one-sided at the ends.
Eigen::MatrixXd Gradient(const Eigen::MatrixXd& f) {
  const long n = f.rows();
  Eigen::MatrixXd g(n, f.cols());
  g.row(0) = f.row(1) - f.row(0);
  g.row(n - 1) = f.row(n - 1) - f.row(n - 2);
  for (long i = 1; i + 1 < n; ++i) g.row(i) = (f.row(i + 1) - f.row(i - 1)) / 2.0;
  return g;
}

void CheckParams(const DmpParams& p) {
  if (p.basis < 2 || p.basis > kMaxBasis)
    throw Error(fmt::format("dmp: basis must be 2..{}, got {}", kMaxBasis, p.basis));
  if (!(p.int_dt > 0) || !std::isfinite(p.int_dt))
    throw Error(fmt::format("dmp: int_dt must be positive, got {}", p.int_dt));
  if (!std::isfinite(p.alpha_y) || !std::isfinite(p.beta_y) || !(p.ridge >= 0) ||
      !std::isfinite(p.ridge))
    throw Error(fmt::format("dmp: alpha_y {}, beta_y {} and ridge {} must be finite (ridge >= 0)",
                            p.alpha_y, p.beta_y, p.ridge));
}

}  // namespace

Eigen::VectorXd Dmp::Forcing(double z) const {
  return z * (weights_ * Activations(z, centers_, widths_));
}

Dmp Dmp::Fit(const std::vector<double>& t, const Eigen::MatrixXd& y, const DmpParams& params) {
  const int n = static_cast<int>(t.size());
  if (n < 3) throw Error(fmt::format("dmp: a demonstration needs at least 3 samples, got {}", n));
  if (n > kMaxSamples)
    throw Error(fmt::format("dmp: {} samples is more than the {} a DMP takes", n, kMaxSamples));
  if (y.rows() != n) throw Error(fmt::format("dmp: {} times but {} positions", n, y.rows()));
  CheckParams(params);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(t[static_cast<std::size_t>(i)]) || !y.row(i).allFinite())
      throw Error(fmt::format("dmp: sample {} is not finite", i));
    if (i > 0 && !(t[static_cast<std::size_t>(i)] > t[static_cast<std::size_t>(i - 1)]))
      throw Error(fmt::format("dmp: times must increase (sample {}: {} after {})", i,
                              t[static_cast<std::size_t>(i)], t[static_cast<std::size_t>(i - 1)]));
  }
  Dmp d;
  d.params_ = params;
  // Times from 0, as movement_primitives expects them (its basis assumes a start at 0).
  Eigen::MatrixXd T(n, 1);
  for (int i = 0; i < n; ++i) T(i, 0) = t[static_cast<std::size_t>(i)] - t.front();
  d.tau_ = T(n - 1, 0);
  d.start_ = y.row(0).transpose();
  d.goal_ = y.row(n - 1).transpose();
  MakeBasis(params.basis, d.tau_, params.int_dt, d.centers_, d.widths_);
  std::vector<double> shifted(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) shifted[static_cast<std::size_t>(i)] = T(i, 0);
  Eigen::MatrixXd v, a;
  DemoDerivatives(shifted, y, params.allow_final_velocity, v, a);
  const double tau = d.tau_, alpha = d.alpha_z();
  Eigen::MatrixXd phi(n, params.basis);
  Eigen::MatrixXd target(n, y.cols());
  for (int i = 0; i < n; ++i) {
    const double z = Phase(T(i, 0), alpha, tau, params.int_dt);
    phi.row(i) = (z * Activations(z, d.centers_, d.widths_)).transpose();
    target.row(i) =
        tau * tau * a.row(i) -
        params.alpha_y * (params.beta_y * (d.goal_.transpose() - y.row(i)) - v.row(i) * tau);
  }
  const Eigen::MatrixXd gram =
      phi.transpose() * phi + params.ridge * Eigen::MatrixXd::Identity(params.basis, params.basis);
  // Basis functions with no support in the samples make the Gram matrix singular at lambda = 0:
  // a complete orthogonal decomposition gives the minimum-norm solution, as the library's pinv.
  d.weights_ = gram.completeOrthogonalDecomposition().solve(phi.transpose() * target).transpose();
  return d;
}

void Dmp::DemoDerivatives(const std::vector<double>& t, const Eigen::MatrixXd& y,
                          bool allow_final_velocity, Eigen::MatrixXd& v, Eigen::MatrixXd& a) {
  const long n = y.rows();
  if (n < 2 || static_cast<long>(t.size()) != n)
    throw Error(fmt::format("dmp: {} times and {} positions (need >= 2 of each)", t.size(), n));
  Eigen::MatrixXd T(n, 1);
  for (long i = 0; i < n; ++i) T(i, 0) = t[static_cast<std::size_t>(i)];
  const Eigen::VectorXd dt = Gradient(T).col(0);
  v = Gradient(y);
  for (long i = 0; i < n; ++i) v.row(i) /= dt[i];
  if (!allow_final_velocity) v.row(n - 1).setZero();
  a = Gradient(v);
  for (long i = 0; i < n; ++i) a.row(i) /= dt[i];
  a.row(n - 1).setZero();
}

std::vector<double> Dmp::TimeGrid(double run_time, double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw Error(fmt::format("dmp: time step {} s", dt));
  if (!(run_time >= 0) || !std::isfinite(run_time))
    throw Error(fmt::format("dmp: run time {} s", run_time));
  const double count = std::ceil((run_time + dt) / dt);
  if (count > kMaxSamples)
    throw Error(
        fmt::format("dmp: {} s at {} s steps is more than {} samples", run_time, dt, kMaxSamples));
  std::vector<double> out(static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<double>(i) * dt;
  return out;
}

Eigen::MatrixXd Dmp::Rollout(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, double dt,
                             double execution_time, double run_time) const {
  if (start.size() != dims() || goal.size() != dims())
    throw Error(fmt::format("dmp: start and goal need {} values, got {} and {}", dims(),
                            start.size(), goal.size()));
  if (!start.allFinite() || !goal.allFinite()) throw Error("dmp: start and goal must be finite");
  if (!(dt > 0)) throw Error("dmp: the time step must be positive");
  const double tau = execution_time < 0 ? tau_ : execution_time;
  if (!(tau > 0) || !std::isfinite(tau))
    throw Error(fmt::format("dmp: execution time {} s must be positive", tau));
  const std::vector<double> grid = TimeGrid(run_time < 0 ? tau : run_time, dt);
  // A new execution time rebuilds the basis for it, with the same weights (the library's
  // execution_time_ setter).
  Eigen::VectorXd centers = centers_, widths = widths_;
  if (tau != tau_) MakeBasis(params_.basis, tau, params_.int_dt, centers, widths);
  const double alpha = CanonicalAlpha(tau, params_.int_dt);
  const double ay = params_.alpha_y, by = params_.beta_y, int_dt = params_.int_dt;
  const auto forcing = [&](double time) {
    const double z = Phase(time, alpha, tau, int_dt);
    return (z * (weights_ * Activations(z, centers, widths))).eval();
  };
  const auto accel = [&](const Eigen::VectorXd& y, const Eigen::VectorXd& v,
                         const Eigen::VectorXd& f) {
    return ((ay * (by * (goal - y) - tau * v) + f) / (tau * tau)).eval();
  };
  const bool library = params_.integrator == Integrator::kMovementPrimitives;
  Eigen::MatrixXd out(static_cast<long>(grid.size()), dims());
  Eigen::VectorXd y = start, v = Eigen::VectorXd::Zero(dims());
  out.row(0) = y.transpose();
  for (std::size_t k = 1; k < grid.size(); ++k) {
    const double h = grid[k] - grid[k - 1], half = 0.5 * h;
    // movement_primitives evaluates the phase at t_k, t_k + h/2, t_k + h (dmp_step_rk4).
    const double t0 = library ? grid[k] : grid[k - 1];
    const Eigen::VectorXd f0 = forcing(t0), f1 = forcing(t0 + half), f2 = forcing(t0 + h);
    const Eigen::VectorXd c0 = v, k0 = accel(y, c0, f0);
    const Eigen::VectorXd c1 = v + half * k0, k1 = accel(y + half * c0, c1, f1);
    const Eigen::VectorXd c2 = v + half * k1, k2 = accel(y + half * c1, c2, f1);
    const Eigen::VectorXd c3 = v + h * k2, k3 = accel(y + h * c2, c3, f2);
    y += h * (v + h / 6.0 * (k0 + k1 + k2));
    v += h / 6.0 * (k0 + 2 * k1 + 2 * k2 + k3);
    out.row(static_cast<long>(k)) = y.transpose();
  }
  return out;
}

namespace {

std::vector<double> ToArray(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

std::string Dmp::ToJson() const {
  nlohmann::ordered_json j;
  j["type"] = "discrete_dmp";
  j["tau"] = tau_;
  j["alpha_y"] = params_.alpha_y;
  j["beta_y"] = params_.beta_y;
  j["alpha_z"] = alpha_z();
  j["int_dt"] = params_.int_dt;
  j["integrator"] = IntegratorName(params_.integrator);
  j["allow_final_velocity"] = params_.allow_final_velocity;
  j["ridge"] = params_.ridge;
  j["centers"] = ToArray(centers_);
  j["widths"] = ToArray(widths_);
  j["start"] = ToArray(start_);
  j["goal"] = ToArray(goal_);
  j["weights"] = nlohmann::json::array();
  for (int d = 0; d < weights_.rows(); ++d)
    j["weights"].push_back(ToArray(weights_.row(d).transpose()));
  return j.dump(2);
}

Dmp Dmp::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
  const auto vec = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_array())
      throw Error(fmt::format("{}: missing or non-array key '{}'", source, key));
    std::vector<double> v;
    for (const auto& x : j[key]) {
      if (!x.is_number()) throw Error(fmt::format("{}: '{}' must hold numbers", source, key));
      v.push_back(x.get<double>());
    }
    return Eigen::VectorXd(Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<long>(v.size())));
  };
  const auto num = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number())
      throw Error(fmt::format("{}: missing or non-numeric key '{}'", source, key));
    return j[key].get<double>();
  };
  Dmp d;
  d.tau_ = num("tau");
  if (!(d.tau_ > 0)) throw Error(fmt::format("{}: 'tau' must be positive", source));
  d.params_.alpha_y = num("alpha_y");
  d.params_.beta_y = num("beta_y");
  d.params_.ridge = num("ridge");
  if (j.contains("int_dt")) d.params_.int_dt = num("int_dt");
  if (j.contains("integrator")) {
    if (!j["integrator"].is_string())
      throw Error(fmt::format("{}: 'integrator' must be a string", source));
    try {
      d.params_.integrator = ParseIntegrator(j["integrator"].get<std::string>());
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", source, e.what()));
    }
  }
  if (j.contains("allow_final_velocity")) {
    if (!j["allow_final_velocity"].is_boolean())
      throw Error(fmt::format("{}: 'allow_final_velocity' must be true or false", source));
    d.params_.allow_final_velocity = j["allow_final_velocity"].get<bool>();
  }
  d.start_ = vec("start");
  d.goal_ = vec("goal");
  const Eigen::VectorXd c = vec("centers"), h = vec("widths");
  if (c.size() != h.size() || c.size() == 0)
    throw Error(
        fmt::format("{}: 'centers' and 'widths' must have the same, non-zero length", source));
  d.params_.basis = static_cast<int>(c.size());
  try {
    CheckParams(d.params_);
    // The basis follows from tau (the stored one is for readers); recomputed, as the library does.
    MakeBasis(d.params_.basis, d.tau_, d.params_.int_dt, d.centers_, d.widths_);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", source, e.what()));
  }
  if (!j.contains("weights") || !j["weights"].is_array() ||
      j["weights"].size() != static_cast<std::size_t>(d.start_.size()))
    throw Error(fmt::format("{}: 'weights' must have one row per dimension", source));
  d.weights_.resize(d.start_.size(), c.size());
  for (int r = 0; r < d.weights_.rows(); ++r) {
    const auto& row = j["weights"][static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != static_cast<std::size_t>(c.size()))
      throw Error(fmt::format("{}: weights row {} must have {} numbers", source, r, c.size()));
    for (int k = 0; k < c.size(); ++k)
      d.weights_(r, k) = row[static_cast<std::size_t>(k)].get<double>();
  }
  if (d.goal_.size() != d.start_.size())
    throw Error(fmt::format("{}: 'start' and 'goal' differ in length", source));
  if (!d.start_.allFinite() || !d.goal_.allFinite() || !d.weights_.allFinite() ||
      !std::isfinite(d.tau_))
    throw Error(fmt::format("{}: 'tau', 'start', 'goal' and 'weights' must be finite", source));
  return d;
}

}  // namespace cad2skill::dmp
