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
  // movement_primitives' canonical_system_alpha and phase: N = 2000 steps of 1 ms.
  EXPECT_DOUBLE_EQ(dmp.alpha_z(), (1 - std::pow(0.01, 1.0 / 2000)) * 2000);
  EXPECT_NEAR(Dmp::Phase(2.0, dmp.alpha_z(), 2.0, 0.001), 0.01, 1e-15);
  EXPECT_DOUBLE_EQ(dmp.centers()[0], 1.0);
  EXPECT_NEAR(dmp.centers()[19], 0.01, 1e-15);
  EXPECT_NEAR(dmp.widths()[0], -std::log(0.8) / std::pow(dmp.centers()[1] - 1.0, 2), 1e-9);
  EXPECT_DOUBLE_EQ(dmp.widths()[19], dmp.widths()[18]);
  EXPECT_DOUBLE_EQ(dmp.tau(), 2.0);
  EXPECT_EQ(dmp.weights().rows(), 3);
  EXPECT_EQ(dmp.weights().cols(), 20);
  // f(z) vanishes with the phase.
  EXPECT_LT(dmp.Forcing(1e-9).norm(), 1e-6);
}

// movement_primitives' determine_forces on a hand-computed case: np.gradient(y) / np.gradient(t)
// with the last velocity and the last acceleration set to 0.
TEST(Dmp, DemonstrationDerivativesZeroTheEnds) {
  const std::vector<double> t = {0, 0.1, 0.3, 0.6};
  Eigen::MatrixXd y(4, 1);
  y << 0, 1, 4, 9;
  Eigen::MatrixXd v, a;
  Dmp::DemoDerivatives(t, y, false, v, a);
  // np.gradient(t) = [0.1, 0.15, 0.25, 0.3]; np.gradient(y) = [1, 2, 4, 5].
  const double v0 = 1 / 0.1, v1 = 2 / 0.15, v2 = 4 / 0.25;
  EXPECT_DOUBLE_EQ(v(0, 0), v0);
  EXPECT_DOUBLE_EQ(v(1, 0), v1);
  EXPECT_DOUBLE_EQ(v(2, 0), v2);
  EXPECT_EQ(v(3, 0), 0.0);
  // The gradient of [v0, v1, v2, 0]: [v1 - v0, (v2 - v0) / 2, (0 - v1) / 2, 0 - v2] / dt.
  EXPECT_DOUBLE_EQ(a(0, 0), (v1 - v0) / 0.1);
  EXPECT_DOUBLE_EQ(a(1, 0), (v2 - v0) / 2 / 0.15);
  EXPECT_DOUBLE_EQ(a(2, 0), (0 - v1) / 2 / 0.25);
  EXPECT_EQ(a(3, 0), 0.0);
  Dmp::DemoDerivatives(t, y, true, v, a);  // allow_final_velocity: the one-sided difference stays
  EXPECT_DOUBLE_EQ(v(3, 0), 5 / 0.3);
  EXPECT_EQ(a(3, 0), 0.0);
}

// numpy's arange(0, tau + dt, dt): the grid's last time can lie up to dt past tau.
TEST(Dmp, TimeGridIsNumpysArange) {
  const std::vector<std::pair<double, std::size_t>> cases = {
      {1.1, 112}, {1.2, 121}, {1.3, 131}, {34.0 / 30, 115}, {41.0 / 30, 138}};
  for (const auto& [tau, n] : cases) {
    const auto g = Dmp::TimeGrid(tau, 0.01);
    EXPECT_EQ(g.size(), n) << tau;
    EXPECT_DOUBLE_EQ(g[5], 5 * 0.01);
  }
  EXPECT_THROW(Dmp::TimeGrid(1, 0), Error);
  EXPECT_THROW(Dmp::TimeGrid(1e9, 1e-9), Error) << "a bounded count, not gigabytes";
}

// One step of movement_primitives' RK4 (dmp_step_rk4), computed here by hand: the phase at
// t_1, t_1 + h/2 and t_1 + h for the step from t_0 = 0 to t_1 = h; textbook RK4 differs.
TEST(Dmp, OneRk4StepEvaluatesThePhaseOneStepLater) {
  const std::string json = R"({"tau": 1.0, "alpha_y": 25, "beta_y": 6.25, "ridge": 0,
      "centers": [1, 0.5, 0.1], "widths": [1, 1, 1], "start": [0.0], "goal": [1.0],
      "weights": [[30.0, -20.0, 50.0]]})";
  const Dmp d = Dmp::FromJson(json, "test");
  const double h = 0.1, tau = 1.0, ay = 25, by = 6.25, g = 1.0;
  const auto forcing = [&](double t) {
    const double z = Dmp::Phase(t, d.alpha_z(), tau, 0.001);
    Eigen::Vector3d psi;
    for (int i = 0; i < 3; ++i)
      psi[i] = std::exp(-d.widths()[i] * (z - d.centers()[i]) * (z - d.centers()[i]));
    return z * (Eigen::RowVector3d(30, -20, 50).dot(psi)) / psi.sum();
  };
  const auto acc = [&](double y, double v, double f) {
    return (ay * (by * (g - y) - tau * v) + f) / (tau * tau);
  };
  const auto step = [&](double t0) {
    const double f0 = forcing(t0), f1 = forcing(t0 + h / 2), f2 = forcing(t0 + h);
    const double y = 0, v = 0;
    const double k0 = acc(y, v, f0);
    const double k1 = acc(y + h / 2 * v, v + h / 2 * k0, f1);
    const double k2 = acc(y + h / 2 * (v + h / 2 * k0), v + h / 2 * k1, f1);
    (void)f2;  // K3 enters the velocity only
    return y + h * (v + h / 6 * (k0 + k1 + k2));
  };
  const Eigen::MatrixXd r = d.Rollout(Eigen::VectorXd::Zero(1), Eigen::VectorXd::Ones(1), h);
  EXPECT_NEAR(r(1, 0), step(h), 1e-15);
  EXPECT_GT(std::abs(step(h) - step(0)), 1e-6) << "the shift must matter in this test";
  std::string textbook = json;
  textbook.replace(textbook.find("\"ridge\""), 0, "\"integrator\": \"rk4-textbook\", ");
  const Dmp t = Dmp::FromJson(textbook, "test");
  EXPECT_EQ(t.params().integrator, Integrator::kRk4Textbook);
  EXPECT_NEAR(t.Rollout(Eigen::VectorXd::Zero(1), Eigen::VectorXd::Ones(1), h)(1, 0), step(0),
              1e-15);
  EXPECT_EQ(r.rows(), 11);  // arange(0, 1.1, 0.1)
}

TEST(Dmp, RidgeZeroReproducesTheDemonstration) {
  // A 0.45 m reach with a 6 cm lift, fitted with lambda = 0 and reproduced at the demonstration's
  // times. movement_primitives' RK4 evaluates the forcing term one step late, so it follows the
  // demonstration less closely at coarse steps (measured: 9.8 mm RMS at 1/30 s, 3.7 mm at the
  // library's default 0.01 s; textbook RK4 2.1-2.3 mm).
  const Demo d = Curve();
  const auto error = [&](const Dmp& m, double dt, double* worst) {
    const Eigen::MatrixXd r = m.Reproduce(dt);
    double sum = 0;
    *worst = 0;
    for (long i = 0; i < d.y.rows(); ++i) {
      const long k = std::lround(d.t[static_cast<std::size_t>(i)] / dt);
      const double e = (r.row(k) - d.y.row(i)).norm();
      sum += e * e;
      *worst = std::max(*worst, e);
    }
    return std::sqrt(sum / static_cast<double>(d.y.rows()));
  };
  double worst = 0;
  const Dmp library = Dmp::Fit(d.t, d.y, {});
  EXPECT_LT(error(library, 0.01, &worst), 0.0045);
  EXPECT_LT(worst, 0.007);
  const double coarse = error(library, 1.0 / 30, &worst);
  EXPECT_LT(coarse, 0.012);
  DmpParams p;
  p.integrator = Integrator::kRk4Textbook;
  const Dmp textbook = Dmp::Fit(d.t, d.y, p);
  EXPECT_LT(error(textbook, 1.0 / 30, &worst), 0.003);
  EXPECT_LT(worst, 0.008);
  // More basis functions follow it more closely.
  DmpParams fine;
  fine.basis = 50;
  EXPECT_LT(error(Dmp::Fit(d.t, d.y, fine), 1.0 / 30, &worst), coarse);
}

TEST(Dmp, AdaptationReachesTheNewGoal) {
  const Demo d = Curve();
  const Dmp dmp = Dmp::Fit(d.t, d.y, {});
  const Eigen::Vector3d start(0.0, 0.0, 0.35), goal(0.55, -0.15, 0.05);
  const Eigen::MatrixXd r = dmp.Rollout(start, goal, 0.01);
  EXPECT_LT((r.row(0).transpose() - start).norm(), 1e-12);
  // At tau the forcing term has not died out (the library behaves the same): near the goal;
  // integrated on to 3 tau, within 0.5 mm of it.
  EXPECT_LT((r.row(r.rows() - 1).transpose() - goal).norm(), 0.005);
  const Eigen::MatrixXd longer = dmp.Rollout(start, goal, 0.01, -1, 3 * dmp.tau());
  EXPECT_EQ(longer.rows(), static_cast<long>(Dmp::TimeGrid(6.0, 0.01).size()));
  EXPECT_LT((longer.row(longer.rows() - 1).transpose() - goal).norm(), 5e-4);
  // Tau scaling: the same path at half the speed ends where it would, at twice the time.
  const Eigen::MatrixXd slow = dmp.Rollout(start, goal, 0.01, 2 * dmp.tau(), 6 * dmp.tau());
  EXPECT_LT((slow.row(slow.rows() - 1).transpose() - goal).norm(), 5e-4);
  EXPECT_LT((slow.row(2 * 100) - longer.row(100)).norm(), 0.003);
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
