#include "render/path_lanes.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/rng.h"
#include "render/bsdf.h"

namespace cad2skill::render {
namespace {

using lanes::F;
using lanes::kWidth;

float U(Rng& rng) { return static_cast<float>(rng.Uniform()); }

// A direction of the hemisphere z > 0 (or below it, with `below`), away from the pole.
Eigen::Vector3f RandomDirection(Rng& rng, bool below = false) {
  const float z = 0.02f + 0.97f * U(rng), phi = 2 * std::numbers::pi_v<float> * U(rng);
  const float r = std::sqrt(1 - z * z);
  return {r * std::cos(phi), r * std::sin(phi), below ? -z : z};
}

TEST(PathLanes, SinCosMatchesTheLibraryOverFourPi) {
  float worst = 0;
  for (int i = 0; i <= 20000; i += kWidth) {
    F x;
    for (int l = 0; l < kWidth; ++l) x[l] = 4 * std::numbers::pi_v<float> * (i + l) / 20000.f;
    F s, c;
    lanes::SinCos(x, &s, &c);
    for (int l = 0; l < kWidth; ++l) {
      worst = std::max(worst, std::abs(s[l] - static_cast<float>(std::sin(double(x[l])))));
      worst = std::max(worst, std::abs(c[l] - static_cast<float>(std::cos(double(x[l])))));
    }
  }
  EXPECT_LT(worst, 1e-6f);
}

TEST(PathLanes, BasisIsOrthonormalAndRightHanded) {
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    F n[3], t[3], b[3];
    Eigen::Vector3f ns[kWidth];
    for (int l = 0; l < kWidth; ++l) {
      ns[l] = RandomDirection(rng, l % 2 == 1);  // both signs of z
      for (int c = 0; c < 3; ++c) n[c][l] = ns[l][c];
    }
    lanes::Basis(n, t, b);
    for (int l = 0; l < kWidth; ++l) {
      const Eigen::Vector3f tv(t[0][l], t[1][l], t[2][l]), bv(b[0][l], b[1][l], b[2][l]);
      EXPECT_NEAR(tv.norm(), 1, 1e-5);
      EXPECT_NEAR(bv.norm(), 1, 1e-5);
      EXPECT_NEAR(tv.dot(bv), 0, 1e-5);
      EXPECT_NEAR(tv.dot(ns[l]), 0, 1e-5);
      EXPECT_NEAR((tv.cross(bv) - ns[l]).norm(), 0, 1e-5);
    }
  }
}

// The lanes' BSDF against render/bsdf.h's, one random material, view and light per lane,
// including views and lights below the surface, pure Lambertian (specular 0) and metals.
TEST(PathLanes, BsdfMatchesTheScalarBsdfLaneByLane) {
  Rng rng(11);
  double sum_relative = 0;
  int values = 0;
  for (int i = 0; i < 4000; ++i) {
    BsdfParams params[kWidth];
    Eigen::Vector3f wo[kWidth], wi[kWidth];
    F base[3], rough, metal, spec, wo_l[3], wi_l[3];
    for (int l = 0; l < kWidth; ++l) {
      BsdfParams& p = params[l];
      p.base_color = {U(rng), U(rng), U(rng)};
      p.roughness = i % 7 == 0 ? 0.f : U(rng);
      p.metallic = i % 5 == 0 ? 1.f : U(rng);
      p.specular = i % 3 == 0 ? 0.f : U(rng);
      wo[l] = RandomDirection(rng, i % 11 == 0 && l == 1);
      wi[l] = RandomDirection(rng, i % 13 == 0 && l == 2);
      for (int c = 0; c < 3; ++c) {
        base[c][l] = p.base_color[c];
        wo_l[c][l] = wo[l][c];
        wi_l[c][l] = wi[l][c];
      }
      rough[l] = p.roughness;
      metal[l] = p.metallic;
      spec[l] = p.specular;
    }
    const lanes::View view = lanes::MakeView(base, rough, metal, spec, wo_l);
    F f[3], pdf;
    lanes::EvalPdf(view, wi_l, f, &pdf);
    F u[3];
    for (auto& v : u)
      for (int l = 0; l < kWidth; ++l) v[l] = U(rng);
    F sampled[3];
    const lanes::I ok = lanes::SampleDirection(view, u[0], u[1], u[2], sampled);
    for (int l = 0; l < kWidth; ++l) {
      SCOPED_TRACE(testing::Message() << "case " << i << " lane " << l);
      const Bsdf bsdf(params[l]);
      const Bsdf::View scalar(bsdf, wo[l]);
      float pdf_s;
      const Eigen::Vector3f f_s = scalar.EvalPdf(wi[l], &pdf_s);
      // A sharp lobe's D is ill-conditioned in the half vector's z (1 - z^2 (1 - alpha^2) near
      // the peak): one rounding there moves it by 2e-5 at roughness 0.3, 2e-3 at roughness 0 (alpha
      // 1e-3). So each value within 1e-2, and their mean relative difference below 1e-6.
      const auto relative = [&](float lane, float reference) {
        const double r =
            std::abs(double(lane) - reference) / std::max(1.0, std::abs(double(reference)));
        sum_relative += r;
        ++values;
        return r;
      };
      EXPECT_LT(relative(pdf[l], pdf_s), 1e-2);
      for (int c = 0; c < 3; ++c) EXPECT_LT(relative(f[c][l], f_s[c]), 1e-2);
      Eigen::Vector3f wi_s = Eigen::Vector3f::Zero();
      const bool ok_s = scalar.SampleDirection(u[0][l], u[1][l], u[2][l], &wi_s);
      // The polynomial sin and cos differ from the library's by about 1e-7: a sample within
      // 1e-6 of the surface may fall either side of it.
      if (std::abs(wi_s.z()) > 1e-5f) {
        EXPECT_EQ(ok[l] != 0, ok_s);
      }
      if (ok_s) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(sampled[c][l], wi_s[c], 2e-5f);
      }
    }
  }
  EXPECT_LT(sum_relative / values, 1e-6);
}

TEST(PathLanes, PowerHeuristicAndNormalizeHandleZero) {
  const F a{0, 1, 2, 0}, b{0, 1, 0, 3};
  const F w = lanes::PowerHeuristic(a, b);
  EXPECT_EQ(w[0], 0.f);
  EXPECT_FLOAT_EQ(w[1], 0.5f);
  EXPECT_EQ(w[2], 1.f);
  EXPECT_EQ(w[3], 0.f);
  F v[3] = {F{0, 3, 0, 1}, F{0, 4, 0, 1}, F{0, 0, 2, 1}};
  lanes::Normalize(v);
  EXPECT_EQ(v[0][0], 0.f);  // the zero vector stays
  EXPECT_FLOAT_EQ(v[0][1], 0.6f);
  EXPECT_FLOAT_EQ(v[1][1], 0.8f);
  EXPECT_FLOAT_EQ(v[2][2], 1.f);
  EXPECT_FLOAT_EQ(v[0][3] * v[0][3] + v[1][3] * v[1][3] + v[2][3] * v[2][3], 1.f);
}

}  // namespace
}  // namespace cad2skill::render
