#include "render/bsdf.h"

#include <gtest/gtest.h>

#include "core/rng.h"

namespace cad2skill::render {
namespace {

// Directional albedo E[f cos / pdf] by importance sampling, and the pdf's integral by uniform
// hemisphere sampling.
struct Estimate {
  Eigen::Vector3f albedo = Eigen::Vector3f::Zero();          // importance sampled
  Eigen::Vector3f albedo_uniform = Eigen::Vector3f::Zero();  // uniform hemisphere sampling
  double pdf_integral = 0;
};

Estimate Integrate(const Bsdf& bsdf, const Eigen::Vector3f& wo, int n, std::uint64_t seed) {
  Rng rng(seed);
  Estimate e;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3f wi;
    float pdf;
    const float u0 = float(rng.Uniform()), u1 = float(rng.Uniform()), u2 = float(rng.Uniform());
    if (bsdf.Sample(wo, u0, u1, u2, &wi, &pdf)) e.albedo += bsdf.Eval(wo, wi) * (wi.z() / pdf);
    // Uniform hemisphere sample for the pdf's integral.
    const double z = rng.Uniform(), phi = 2 * std::numbers::pi * rng.Uniform();
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    const Eigen::Vector3f wu(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
    e.pdf_integral += bsdf.Pdf(wo, wu) * 2 * std::numbers::pi;
    e.albedo_uniform += bsdf.Eval(wo, wu) * (wu.z() * 2 * std::numbers::pi_v<float>);
  }
  e.albedo /= float(n);
  e.albedo_uniform /= float(n);
  e.pdf_integral /= n;
  return e;
}

Eigen::Vector3f Dir(float cos_theta) {
  return Eigen::Vector3f(std::sqrt(1 - cos_theta * cos_theta), 0, cos_theta);
}

TEST(Bsdf, LambertianWithoutSpecularReflectsItsAlbedo) {
  BsdfParams p;
  p.base_color = Eigen::Vector3f(1, 0.5f, 0.25f);
  p.specular = 0;
  p.roughness = 1;
  const Bsdf bsdf(p);
  for (float c : {1.0f, 0.5f, 0.1f}) {
    const Estimate e = Integrate(bsdf, Dir(c), 100000, 1);
    EXPECT_NEAR(e.albedo.x(), 1.0, 1e-3) << c;
    EXPECT_NEAR(e.albedo.y(), 0.5, 1e-3) << c;
    EXPECT_NEAR(e.pdf_integral, 1.0, 0.02) << c;
  }
}

// GGX furnace: white metals (F0 = 1) and white dielectrics reflect at most everything. Single-
// scattering microfacets lose the energy of multiple bounces: a white metal keeps over 95% up to
// roughness 0.3 seen within 45 degrees of the normal, and about 30% at roughness 1 seen head-on
// (the measured range is in docs/rendering.md). The sampler agrees with uniform sampling.
TEST(Bsdf, GgxConservesEnergy) {
  for (float metallic : {0.f, 1.f}) {
    for (float roughness : {0.05f, 0.3f, 0.6f, 1.0f}) {
      for (float specular : {0.f, 0.5f, 1.f}) {
        for (float c : {1.0f, 0.7f, 0.3f, 0.1f}) {
          BsdfParams p;
          p.base_color = Eigen::Vector3f::Ones();
          p.metallic = metallic;
          p.roughness = roughness;
          p.specular = specular;
          const Estimate e = Integrate(Bsdf(p), Dir(c), 40000, 7);
          SCOPED_TRACE(testing::Message() << "metallic " << metallic << " roughness " << roughness
                                          << " specular " << specular << " cos " << c);
          EXPECT_LE(e.albedo.maxCoeff(), 1.01f);
          EXPECT_GE(e.albedo.minCoeff(), 0.25f);
          if (roughness >= 0.6f) {  // uniform sampling is too noisy for sharper lobes
            EXPECT_NEAR(e.albedo.x(), e.albedo_uniform.x(), 0.03f);
            // Specular samples reflected below the horizon are rejected, so the pdf's integral
            // over the hemisphere is at most 1.
            EXPECT_LE(e.pdf_integral, 1.03);
          }
          if (metallic == 1 && roughness <= 0.3f && c >= 0.7f) {
            EXPECT_GE(e.albedo.minCoeff(), 0.95f);
          }
        }
      }
    }
  }
}

TEST(Bsdf, BelowTheSurfaceIsBlack) {
  const Bsdf bsdf(BsdfParams{});
  EXPECT_EQ(bsdf.Eval(Dir(0.5f), Eigen::Vector3f(0, 0, -1)), Eigen::Vector3f::Zero());
  EXPECT_EQ(bsdf.Pdf(Eigen::Vector3f(0, 0, -1), Dir(0.5f)), 0.f);
}

}  // namespace
}  // namespace cad2skill::render
