// Gaussian mixture by expectation-maximisation with k-means++ initialisation and full
// covariances, floored so that no component collapses. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace cad2skill::segmentation {

struct GmmOptions {
  int max_iterations = 300;
  double tolerance = 1e-8;         // stop when the mean log-likelihood gains less
  double covariance_floor = 1e-6;  // added to each covariance's diagonal (m^2)
  std::uint64_t seed = 0;
};

struct Gmm {
  std::vector<double> weights;
  std::vector<Eigen::VectorXd> means;
  std::vector<Eigen::MatrixXd> covariances;
  double mean_log_likelihood = 0;
  int iterations = 0;
  bool converged = false;

  // Fits k components to the rows of `x`. Throws Error when there are fewer rows than k or a
  // value is not finite.
  static Gmm Fit(const Eigen::MatrixXd& x, int k, const GmmOptions& options = {});
  // Posterior probability of each component per row (rows x k).
  Eigen::MatrixXd Responsibilities(const Eigen::MatrixXd& x) const;
  // Most probable component per row.
  std::vector<int> Predict(const Eigen::MatrixXd& x) const;
};

}  // namespace cad2skill::segmentation
