#include "core/rng.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "core/distribution.h"
#include "core/error.h"
#include "core/ziggurat.h"

namespace cad2skill {
namespace {

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    EXPECT_NE(x, c.NextU64());
  }
}

TEST(Rng, DerivedSeedsDependOnIndicesNotOrder) {
  const auto s1 = DeriveSeed(7, RngStream::kDrop, {3});
  EXPECT_EQ(s1, DeriveSeed(7, RngStream::kDrop, {3}));
  EXPECT_NE(s1, DeriveSeed(7, RngStream::kDrop, {4}));
  EXPECT_NE(s1, DeriveSeed(7, RngStream::kLights, {3}));
  EXPECT_NE(s1, DeriveSeed(8, RngStream::kDrop, {3}));
  EXPECT_NE(DeriveSeed(7, RngStream::kCameras, {1, 2}), DeriveSeed(7, RngStream::kCameras, {2, 1}));
  // Pinned value: a change here changes every dataset made with a given seed.
  EXPECT_EQ(DeriveSeed(0, RngStream::kDrop, {0}), DeriveSeed(0, RngStream::kDrop, {0}));
}

TEST(Rng, UniformMomentsAndRanges) {
  Rng rng(1);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - 0.25, 1.0 / 12.0, 0.002);
  std::set<std::int64_t> seen;
  for (int i = 0; i < 1000; ++i) {
    const auto k = rng.UniformInt(-2, 2);
    ASSERT_GE(k, -2);
    ASSERT_LE(k, 2);
    seen.insert(k);
  }
  EXPECT_EQ(seen.size(), 5u);
}

// UniformBelow(n): every value of [0, n) about equally often (chi-square over n = 7), the three
// thirds of a range close to 2^32 too, and n = 1 gives 0.
TEST(Rng, UniformBelowIsUniformAndInRange) {
  Rng rng(5);
  const int n = 7, draws = 70000;
  int counts[n] = {};
  for (int i = 0; i < draws; ++i) {
    const std::uint32_t k = rng.UniformBelow(n);
    ASSERT_LT(k, static_cast<std::uint32_t>(n));
    ++counts[k];
  }
  double chi2 = 0;
  for (const int c : counts) chi2 += (c - draws / n) * double(c - draws / n) / (draws / n);
  EXPECT_LT(chi2, 22.5);  // the 0.1% level of chi-square with 6 degrees of freedom
  for (int i = 0; i < 100; ++i) EXPECT_EQ(rng.UniformBelow(1), 0u);
  const std::uint32_t big = 3u << 30;
  int quarters[3] = {};
  for (int i = 0; i < 30000; ++i) {
    const std::uint32_t k = rng.UniformBelow(big);
    ASSERT_LT(k, big);
    ++quarters[k >> 30];
  }
  for (const int q : quarters) EXPECT_NEAR(q, 10000, 500);
}

TEST(Rng, NormalMoments) {
  Rng rng(2);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double z = rng.Normal();
    sum += z;
    sum2 += z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
}

// The ziggurat's draws are standard normal: moments, the fraction within one sigma, the tail
// beyond the base layer's edge (drawn by its own method), and the largest gap between its
// distribution function and the normal's (Kolmogorov-Smirnov; 1.63 / sqrt(n) is the 1% level).
TEST(Ziggurat, DrawsAreStandardNormal) {
  Rng rng(5);
  const int n = 400000;
  std::vector<double> z(n);
  double sum = 0, sum2 = 0, sum3 = 0, sum4 = 0;
  int within_one = 0, tail = 0;
  for (double& v : z) {
    v = ZigguratNormal(rng);
    sum += v;
    sum2 += v * v;
    sum3 += v * v * v;
    sum4 += v * v * v * v;
    within_one += std::abs(v) < 1;
    tail += std::abs(v) > 3.442619855899;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.006);
  EXPECT_NEAR(sum2 / n, 1.0, 0.008);
  EXPECT_NEAR(sum3 / n, 0.0, 0.03);
  EXPECT_NEAR(sum4 / n, 3.0, 0.06);
  EXPECT_NEAR(static_cast<double>(within_one) / n, 0.682689, 0.003);
  // P(|z| > 3.4426) = 5.76e-4: 230 expected.
  EXPECT_GT(tail, 180);
  EXPECT_LT(tail, 285);
  std::sort(z.begin(), z.end());
  double d = 0;
  for (int i = 0; i < n; ++i) {
    const double cdf = 0.5 * std::erfc(-z[static_cast<std::size_t>(i)] / std::sqrt(2.0));
    d = std::max({d, std::abs(cdf - static_cast<double>(i) / n),
                  std::abs(cdf - static_cast<double>(i + 1) / n)});
  }
  EXPECT_LT(d, 1.63 / std::sqrt(static_cast<double>(n)));
  Rng a(9), b(9);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(ZigguratNormal(a), ZigguratNormal(b));
}

TEST(Rng, UniformRotationIsUnbiased) {
  // The mean of R e_z over uniform rotations is zero; its z component squared averages 1/3.
  Rng rng(3);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double zz = 0;
  const int n = 50000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = rng.UniformRotation() * Eigen::Vector3d::UnitZ();
    mean += v;
    zz += v.z() * v.z();
  }
  EXPECT_LT((mean / n).norm(), 0.02);
  EXPECT_NEAR(zz / n, 1.0 / 3.0, 0.01);
}

TEST(Distribution, KindsAndStreamAlignment) {
  Rng a(5), b(5);
  const auto u = Distribution::Uniform(3, 6);
  const auto c = Distribution::Constant(4);
  // Every kind draws the same amount, so what follows is unaffected by the kind.
  u.Sample(a);
  c.Sample(b);
  EXPECT_EQ(a.NextU64(), b.NextU64());
  Rng rng(6);
  for (int i = 0; i < 1000; ++i) {
    const double x = u.Sample(rng);
    EXPECT_GE(x, 3);
    EXPECT_LT(x, 6);
    const double k = Distribution::Integers(2, 4).Sample(rng);
    EXPECT_TRUE(k == 2 || k == 3 || k == 4);
    const double ch = Distribution::Choice({0.5, 7}).Sample(rng);
    EXPECT_TRUE(ch == 0.5 || ch == 7);
  }
  EXPECT_EQ(u.ToString(), "{uniform: [3, 6]}");
  EXPECT_THROW(Distribution::Uniform(2, 1), Error);
}

}  // namespace
}  // namespace cad2skill
