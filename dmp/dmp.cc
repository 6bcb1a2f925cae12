#include "dmp/dmp.h"

#include <cmath>

#include <fmt/format.h>
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace cad2skill::dmp {

double Dmp::AlphaZ() { return -std::log(0.01); }

void Dmp::MakeBasis() {
  const int n = params_.basis;
  centers_.resize(n);
  widths_.resize(n);
  for (int i = 0; i < n; ++i)
    centers_[i] = n == 1 ? 1.0 : std::exp(-AlphaZ() * i / static_cast<double>(n - 1));
  for (int i = 0; i + 1 < n; ++i) {
    const double d = centers_[i + 1] - centers_[i];
    widths_[i] = -std::log(0.8) / (d * d);
  }
  widths_[n - 1] = n > 1 ? widths_[n - 2] : 1.0;
}

namespace {

// Normalised, phase-scaled activations: z psi_i(z) / sum psi(z).
Eigen::VectorXd Features(double z, const Eigen::VectorXd& c, const Eigen::VectorXd& h) {
  Eigen::VectorXd psi = (-(h.array() * (z - c.array()).square())).exp();
  const double sum = psi.sum();
  if (!(sum > 1e-300)) return Eigen::VectorXd::Zero(c.size());
  return z * psi / sum;
}

}  // namespace

Eigen::VectorXd Dmp::Forcing(double z) const { return weights_ * Features(z, centers_, widths_); }

Dmp Dmp::Fit(const std::vector<double>& t, const Eigen::MatrixXd& y, const DmpParams& params) {
  const int n = static_cast<int>(t.size());
  if (n < 3) throw Error(fmt::format("dmp: a demonstration needs at least 3 samples, got {}", n));
  if (y.rows() != n) throw Error(fmt::format("dmp: {} times but {} positions", n, y.rows()));
  if (params.basis < 1) throw Error("dmp: basis must be at least 1");
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(t[static_cast<std::size_t>(i)]) || !y.row(i).allFinite())
      throw Error(fmt::format("dmp: sample {} is not finite", i));
    if (i > 0 && !(t[static_cast<std::size_t>(i)] > t[static_cast<std::size_t>(i - 1)]))
      throw Error(fmt::format("dmp: times must increase (sample {}: {} after {})", i,
                              t[static_cast<std::size_t>(i)], t[static_cast<std::size_t>(i - 1)]));
  }
  Dmp d;
  d.params_ = params;
  d.tau_ = t.back() - t.front();
  d.start_ = y.row(0).transpose();
  d.goal_ = y.row(n - 1).transpose();
  d.MakeBasis();
  // Velocities and accelerations by central differences (one-sided at the ends), on the
  // demonstration's own time stamps.
  const int dims = static_cast<int>(y.cols());
  Eigen::MatrixXd v(n, dims), a(n, dims);
  const auto gradient = [&](const Eigen::MatrixXd& x, Eigen::MatrixXd& out) {
    for (int i = 0; i < n; ++i) {
      const int lo = std::max(0, i - 1), hi = std::min(n - 1, i + 1);
      out.row(i) = (x.row(hi) - x.row(lo)) /
                   (t[static_cast<std::size_t>(hi)] - t[static_cast<std::size_t>(lo)]);
    }
  };
  gradient(y, v);
  gradient(v, a);
  const double tau = d.tau_;
  Eigen::MatrixXd phi(n, params.basis);
  Eigen::MatrixXd target(n, dims);
  for (int i = 0; i < n; ++i) {
    const double z = std::exp(-AlphaZ() * (t[static_cast<std::size_t>(i)] - t.front()) / tau);
    phi.row(i) = Features(z, d.centers_, d.widths_).transpose();
    target.row(i) =
        tau * tau * a.row(i) -
        params.alpha_y * (params.beta_y * (d.goal_.transpose() - y.row(i)) - tau * v.row(i));
  }
  const Eigen::MatrixXd gram =
      phi.transpose() * phi + params.ridge * Eigen::MatrixXd::Identity(params.basis, params.basis);
  // Basis functions with no support in the samples make the Gram matrix singular at lambda = 0:
  // a complete orthogonal decomposition gives the minimum-norm solution then.
  d.weights_ = gram.completeOrthogonalDecomposition().solve(phi.transpose() * target).transpose();
  return d;
}

Eigen::MatrixXd Dmp::Rollout(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, double dt,
                             double duration) const {
  if (start.size() != dims() || goal.size() != dims())
    throw Error(fmt::format("dmp: start and goal need {} values, got {} and {}", dims(),
                            start.size(), goal.size()));
  if (!(dt > 0)) throw Error("dmp: the time step must be positive");
  if (duration < 0) duration = tau_;
  const int steps = static_cast<int>(std::llround(duration / dt));
  const double tau = tau_, ay = params_.alpha_y, by = params_.beta_y;
  const auto accel = [&](double time, const Eigen::VectorXd& y, const Eigen::VectorXd& v) {
    const double z = std::exp(-AlphaZ() * time / tau);
    return ((ay * (by * (goal - y) - tau * v) + Forcing(z)) / (tau * tau)).eval();
  };
  Eigen::MatrixXd out(steps + 1, dims());
  Eigen::VectorXd y = start, v = Eigen::VectorXd::Zero(dims());
  out.row(0) = y.transpose();
  for (int k = 0; k < steps; ++k) {
    const double time = k * dt;
    const Eigen::VectorXd k1y = v, k1v = accel(time, y, v);
    const Eigen::VectorXd k2y = v + 0.5 * dt * k1v,
                          k2v = accel(time + 0.5 * dt, y + 0.5 * dt * k1y, k2y);
    const Eigen::VectorXd k3y = v + 0.5 * dt * k2v,
                          k3v = accel(time + 0.5 * dt, y + 0.5 * dt * k2y, k3y);
    const Eigen::VectorXd k4y = v + dt * k3v, k4v = accel(time + dt, y + dt * k3y, k4y);
    y += dt / 6 * (k1y + 2 * k2y + 2 * k3y + k4y);
    v += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    out.row(k + 1) = y.transpose();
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
  j["alpha_z"] = AlphaZ();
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
  } catch (const nlohmann::json::parse_error& e) {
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
  d.start_ = vec("start");
  d.goal_ = vec("goal");
  const Eigen::VectorXd c = vec("centers"), h = vec("widths");
  if (c.size() != h.size() || c.size() == 0)
    throw Error(
        fmt::format("{}: 'centers' and 'widths' must have the same, non-zero length", source));
  d.params_.basis = static_cast<int>(c.size());
  d.centers_ = c;
  d.widths_ = h;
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
  return d;
}

}  // namespace cad2skill::dmp
