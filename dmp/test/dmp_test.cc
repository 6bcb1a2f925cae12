// DMPs against known answers: a fit with lambda = 0 reproduces a smooth curve, adaptation
// reaches a new goal, larger lambda gives a smoother and farther reproduction, JSON round trip.
#include "dmp/dmp.h"

#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"

namespace cad2skill::dmp {
namespace {

// A reach-like curve: minimum jerk from a to b with a 6 cm lift in the middle, 30 Hz for 2 s.
struct Demo {
  std::vector<double> t;
  Eigen::MatrixXd y;
};
Demo Curve() {
  Demo d;
  const int n = 61;
  d.y.resize(n, 3);
  const Eigen::Vector3d a(0.1, -0.2, 0.3), b(0.4, 0.1, 0.1);
  for (int i = 0; i < n; ++i) {
    const double s = i / 60.0;
    d.t.push_back(2.0 * s);
    const double m = s * s * s * (10 - 15 * s + 6 * s * s);
    Eigen::Vector3d p = a + m * (b - a);
    p.z() += 0.06 * std::sin(std::numbers::pi * s);
    d.y.row(i) = p.transpose();
  }
  return d;
}

double Rms(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean());
}

// Sum of squared second differences: how much the path bends sample to sample.
double Roughness(const Eigen::MatrixXd& y) {
  double s = 0;
  for (int i = 1; i + 1 < y.rows(); ++i)
    s += (y.row(i + 1) - 2 * y.row(i) + y.row(i - 1)).squaredNorm();
  return s;
}

TEST(Dmp, PhaseAndBasisAreFabischs) {
  const Demo d = Curve();
  const Dmp dmp = Dmp::Fit(d.t, d.y, {});
  EXPECT_DOUBLE_EQ(Dmp::AlphaZ(), -std::log(0.01));
  EXPECT_DOUBLE_EQ(dmp.tau(), 2.0);
  EXPECT_EQ(dmp.weights().rows(), 3);
  EXPECT_EQ(dmp.weights().cols(), 20);
  // f(z) vanishes with the phase.
  EXPECT_LT(dmp.Forcing(1e-9).norm(), 1e-6);
}

TEST(Dmp, RidgeZeroReproducesTheDemonstration) {
  const Demo d = Curve();
  const Dmp dmp = Dmp::Fit(d.t, d.y, {});
  const Eigen::MatrixXd r = dmp.Reproduce(1.0 / 30);
  ASSERT_EQ(r.rows(), d.y.rows());
  // A 0.45 m reach with a 6 cm lift: within 3 mm RMS, 8 mm at worst, the end within 1 mm.
  EXPECT_LT(Rms(r, d.y), 0.003);
  EXPECT_LT((r - d.y).rowwise().norm().maxCoeff(), 0.008);
  EXPECT_LT((r.row(r.rows() - 1) - d.y.row(d.y.rows() - 1)).norm(), 0.001);
  // More basis functions follow it more closely.
  DmpParams fine;
  fine.basis = 50;
  EXPECT_LT(Rms(Dmp::Fit(d.t, d.y, fine).Reproduce(1.0 / 30), d.y), Rms(r, d.y));
}

TEST(Dmp, AdaptationReachesTheNewGoal) {
  const Demo d = Curve();
  const Dmp dmp = Dmp::Fit(d.t, d.y, {});
  const Eigen::Vector3d start(0.0, 0.0, 0.35), goal(0.55, -0.15, 0.05);
  const Eigen::MatrixXd r = dmp.Rollout(start, goal, 0.01);
  EXPECT_LT((r.row(0).transpose() - start).norm(), 1e-12);
  EXPECT_LT((r.row(r.rows() - 1).transpose() - goal).norm(), 0.001);
  // The transformation system is translation invariant: start and goal moved by the same
  // offset move the whole rollout by it.
  const Eigen::Vector3d offset(0.2, -0.1, 0.05);
  const Eigen::MatrixXd base = dmp.Rollout(dmp.start(), dmp.goal(), 0.01);
  const Eigen::MatrixXd moved = dmp.Rollout(dmp.start() + offset, dmp.goal() + offset, 0.01);
  EXPECT_LT(((moved.rowwise() - offset.transpose()) - base).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Dmp, LargerRidgeIsSmootherAndFarther) {
  // On a noisy demonstration (3 mm, as hand tracks are), larger lambda shrinks the weights: it
  // follows less of the noise (a smoother reproduction, less bending sample to sample) and lands
  // farther from the demonstration.
  Demo d = Curve();
  Rng rng(11);
  for (int i = 1; i + 1 < d.y.rows(); ++i)
    for (int k = 0; k < 3; ++k) d.y(i, k) += 0.003 * rng.Normal();
  double last_error = -1, last_roughness = 1e18, last_norm = 1e18;
  for (const double lambda : {0.0, 0.1, 1.0, 10.0}) {
    DmpParams p;
    p.ridge = lambda;
    const Dmp dmp = Dmp::Fit(d.t, d.y, p);
    const Eigen::MatrixXd r = dmp.Reproduce(1.0 / 30);
    const double e = Rms(r, d.y), rough = Roughness(r), norm = dmp.weights().norm();
    EXPECT_GT(e, last_error) << lambda;
    // The paper's two values: 0.1 is smoother than 0. Much larger lambda leaves the plain
    // spring-damper, whose start from rest is abrupt, so bending is compared there only.
    if (lambda <= 0.1) {
      EXPECT_LT(rough, last_roughness) << lambda;
    }
    EXPECT_LT(norm, last_norm) << lambda;
    last_error = e;
    last_roughness = rough;
    last_norm = norm;
  }
}

TEST(Dmp, JsonRoundTripAndBadInput) {
  const Demo d = Curve();
  DmpParams p;
  p.ridge = 0.1;
  const Dmp a = Dmp::Fit(d.t, d.y, p);
  const Dmp b = Dmp::FromJson(a.ToJson(), "reach.json");
  EXPECT_LT((a.Reproduce(0.02) - b.Reproduce(0.02)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_DOUBLE_EQ(b.params().ridge, 0.1);
  EXPECT_THAT([] { Dmp::FromJson("{\"tau\": 1}", "x.json"); },
              ::testing::ThrowsMessage<Error>(
                  ::testing::HasSubstr("x.json: missing or non-numeric key 'alpha_y'")));
  EXPECT_THROW(Dmp::Fit({0, 1}, Eigen::MatrixXd::Zero(2, 3), {}), Error);
  Demo bad = Curve();
  bad.t[5] = bad.t[4];
  EXPECT_THAT([&] { Dmp::Fit(bad.t, bad.y, {}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("sample 5")));
  bad = Curve();
  bad.y(7, 1) = std::nan("");
  EXPECT_THAT([&] { Dmp::Fit(bad.t, bad.y, {}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("sample 7 is not finite")));
}

}  // namespace
}  // namespace cad2skill::dmp
