#include "segmentation/gmm.h"

#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>
#include <Eigen/Cholesky>

#include "core/error.h"
#include "core/rng.h"

namespace cad2skill::segmentation {
namespace {

// log N(x; mean, cov) for each row.
Eigen::VectorXd LogDensity(const Eigen::MatrixXd& x, const Eigen::VectorXd& mean,
                           const Eigen::MatrixXd& cov) {
  const Eigen::LLT<Eigen::MatrixXd> llt(cov);
  const Eigen::MatrixXd l = llt.matrixL();
  const double log_det = 2 * l.diagonal().array().log().sum();
  const Eigen::MatrixXd centred = (x.rowwise() - mean.transpose()).transpose();  // d x n
  const Eigen::MatrixXd solved = llt.matrixL().solve(centred);
  const double d = static_cast<double>(x.cols());
  return (-0.5 *
          (solved.colwise().squaredNorm().array() + log_det + d * std::log(2 * std::numbers::pi)))
      .matrix()
      .transpose();
}

}  // namespace

Eigen::MatrixXd Gmm::Responsibilities(const Eigen::MatrixXd& x) const {
  const int k = static_cast<int>(means.size());
  Eigen::MatrixXd log_p(x.rows(), k);
  for (int c = 0; c < k; ++c)
    log_p.col(c) =
        LogDensity(x, means[static_cast<std::size_t>(c)], covariances[static_cast<std::size_t>(c)])
            .array() +
        std::log(std::max(weights[static_cast<std::size_t>(c)], 1e-300));
  const Eigen::VectorXd max = log_p.rowwise().maxCoeff();
  Eigen::MatrixXd r = (log_p.colwise() - max).array().exp();
  r.array().colwise() /= r.rowwise().sum().array();
  return r;
}

std::vector<int> Gmm::Predict(const Eigen::MatrixXd& x) const {
  const Eigen::MatrixXd r = Responsibilities(x);
  std::vector<int> out(static_cast<std::size_t>(x.rows()));
  for (int i = 0; i < x.rows(); ++i) r.row(i).maxCoeff(&out[static_cast<std::size_t>(i)]);
  return out;
}

Gmm Gmm::Fit(const Eigen::MatrixXd& x, int k, const GmmOptions& options) {
  const int n = static_cast<int>(x.rows()), d = static_cast<int>(x.cols());
  if (k < 1) throw Error("gmm: k must be at least 1");
  if (n < k) throw Error(fmt::format("gmm: {} samples cannot be split into {} components", n, k));
  if (!x.allFinite()) throw Error("gmm: the samples contain NaN or infinite values");
  Rng rng(options.seed);
  // k-means++ seeding, then a few Lloyd iterations.
  std::vector<Eigen::VectorXd> centres;
  centres.push_back(x.row(rng.UniformInt(0, n - 1)).transpose());
  Eigen::VectorXd d2(n);
  while (static_cast<int>(centres.size()) < k) {
    for (int i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& c : centres) best = std::min(best, (x.row(i).transpose() - c).squaredNorm());
      d2[i] = best;
    }
    const double total = d2.sum();
    int pick = rng.UniformInt(0, n - 1);
    if (total > 0) {
      double u = rng.Uniform() * total;
      for (int i = 0; i < n; ++i) {
        u -= d2[i];
        if (u <= 0) {
          pick = i;
          break;
        }
      }
    }
    centres.push_back(x.row(pick).transpose());
  }
  std::vector<int> assign(static_cast<std::size_t>(n), 0);
  for (int it = 0; it < 20; ++it) {
    for (int i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double e =
            (x.row(i).transpose() - centres[static_cast<std::size_t>(c)]).squaredNorm();
        if (e < best) {
          best = e;
          assign[static_cast<std::size_t>(i)] = c;
        }
      }
    }
    for (int c = 0; c < k; ++c) {
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(d);
      int count = 0;
      for (int i = 0; i < n; ++i)
        if (assign[static_cast<std::size_t>(i)] == c) {
          sum += x.row(i).transpose();
          ++count;
        }
      if (count > 0) centres[static_cast<std::size_t>(c)] = sum / count;
    }
  }
  // EM from the hard assignment.
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(n, k);
  for (int i = 0; i < n; ++i) r(i, assign[static_cast<std::size_t>(i)]) = 1;
  Gmm g;
  g.weights.assign(static_cast<std::size_t>(k), 1.0 / k);
  g.means.assign(static_cast<std::size_t>(k), Eigen::VectorXd::Zero(d));
  g.covariances.assign(static_cast<std::size_t>(k), Eigen::MatrixXd::Identity(d, d));
  double last = -std::numeric_limits<double>::infinity();
  for (int it = 0; it < options.max_iterations; ++it) {
    // M step.
    for (int c = 0; c < k; ++c) {
      const auto cs = static_cast<std::size_t>(c);
      const double nk = r.col(c).sum();
      if (nk < 1e-12) {
        // An empty component restarts on the sample the mixture explains worst.
        g.means[cs] = x.row(rng.UniformInt(0, n - 1)).transpose();
        g.covariances[cs] = Eigen::MatrixXd::Identity(d, d) * 1e-2;
        g.weights[cs] = 1.0 / n;
        continue;
      }
      g.weights[cs] = nk / n;
      g.means[cs] = (x.transpose() * r.col(c)) / nk;
      const Eigen::MatrixXd centred = x.rowwise() - g.means[cs].transpose();
      g.covariances[cs] = (centred.transpose() * r.col(c).asDiagonal() * centred) / nk +
                          options.covariance_floor * Eigen::MatrixXd::Identity(d, d);
    }
    // E step and the log-likelihood.
    Eigen::MatrixXd log_p(n, k);
    for (int c = 0; c < k; ++c)
      log_p.col(c) = LogDensity(x, g.means[static_cast<std::size_t>(c)],
                                g.covariances[static_cast<std::size_t>(c)])
                         .array() +
                     std::log(std::max(g.weights[static_cast<std::size_t>(c)], 1e-300));
    const Eigen::VectorXd max = log_p.rowwise().maxCoeff();
    r = (log_p.colwise() - max).array().exp();
    const Eigen::VectorXd sum = r.rowwise().sum();
    r.array().colwise() /= sum.array();
    const double ll = (max.array() + sum.array().log()).mean();
    g.mean_log_likelihood = ll;
    g.iterations = it + 1;
    if (std::abs(ll - last) < options.tolerance) {
      g.converged = true;
      break;
    }
    last = ll;
  }
  return g;
}

}  // namespace cad2skill::segmentation
