// The surface model: Lambertian diffuse plus GGX microfacet specular, blended by metallic as in
// a principled BSDF. Directions are in the local shading frame (normal along +z), pointing
// away from the surface.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

namespace cad2skill::render {

struct BsdfParams {
  Eigen::Vector3f base_color{0.8f, 0.8f, 0.8f};
  float roughness = 0.5f;  // perceptual; GGX alpha = roughness^2
  float metallic = 0.0f;
  float specular = 0.5f;  // dielectric F0 = 0.08 * specular (Blender's convention)
};

inline float Luminance(const Eigen::Vector3f& c) {
  return 0.2126f * c.x() + 0.7152f * c.y() + 0.0722f * c.z();
}

class Bsdf {
 public:
  explicit Bsdf(const BsdfParams& p) : p_(p) {
    alpha_ = std::max(1e-3f, p.roughness * p.roughness);
    const Eigen::Vector3f dielectric = Eigen::Vector3f::Constant(0.08f * p.specular);
    f0_ = dielectric * (1 - p.metallic) + p.base_color * p.metallic;
  }

  // Weight of the diffuse lobe: what the specular reflection at this view angle leaves over.
  float DiffuseWeight(const Eigen::Vector3f& wo) const {
    const float f = SchlickScalar(0.08f * p_.specular, std::abs(wo.z()));
    return (1 - p_.metallic) * (1 - f);
  }

  // f(wo, wi): BSDF value (without the cosine).
  Eigen::Vector3f Eval(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    if (wo.z() <= 0 || wi.z() <= 0) return Eigen::Vector3f::Zero();
    Eigen::Vector3f f = DiffuseWeight(wo) * p_.base_color / std::numbers::pi_v<float>;
    const Eigen::Vector3f h = (wo + wi).normalized();
    const float d = D(h.z());
    const float g = G1(wo.z()) * G1(wi.z());
    const Eigen::Vector3f fr = Schlick(wo.dot(h));
    f += fr * (d * g / (4 * wo.z() * wi.z()));
    return f;
  }

  // The BSDF seen from one outgoing direction: what depends only on wo is computed once, for the
  // several evaluations (light samples, BSDF sample) of one path vertex.
  class View {
   public:
    View(const Bsdf& bsdf, const Eigen::Vector3f& wo) : b_(bsdf), wo_(wo) {
      if (wo.z() <= 0) return;
      ps_ = bsdf.SpecularProbability(wo);
      diffuse_ = bsdf.DiffuseWeight(wo) / std::numbers::pi_v<float> * bsdf.p_.base_color;
      g1_o_ = bsdf.G1(wo.z());
    }
    bool valid() const { return wo_.z() > 0; }

    // f(wo, wi) and the sampling pdf of wi together (one half vector, one D term).
    Eigen::Vector3f EvalPdf(const Eigen::Vector3f& wi, float* pdf) const {
      if (wo_.z() <= 0 || wi.z() <= 0) {
        *pdf = 0;
        return Eigen::Vector3f::Zero();
      }
      const Eigen::Vector3f h = (wo_ + wi).normalized();
      const float d = b_.D(h.z());
      const float o_h = std::abs(wo_.dot(h));
      *pdf = ps_ * d * h.z() / (4 * o_h) + (1 - ps_) * wi.z() / std::numbers::pi_v<float>;
      if (ps_ <= 0) return diffuse_;
      return diffuse_ + b_.Schlick(o_h) * (d * g1_o_ * b_.G1(wi.z()) / (4 * wo_.z() * wi.z()));
    }

    bool SampleDirection(float u0, float u1, float u2, Eigen::Vector3f* wi) const {
      if (wo_.z() <= 0) return false;
      if (u0 < ps_) {
        const float a2 = b_.alpha_ * b_.alpha_;
        const float cos2 = (1 - u1) / (1 + (a2 - 1) * u1);
        const float cos_t = std::sqrt(std::max(0.f, cos2));
        const float sin_t = std::sqrt(std::max(0.f, 1 - cos2));
        const float phi = 2 * std::numbers::pi_v<float> * u2;
        const Eigen::Vector3f h(sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t);
        *wi = 2 * wo_.dot(h) * h - wo_;
      } else {
        const float r = std::sqrt(u1), phi = 2 * std::numbers::pi_v<float> * u2;
        *wi =
            Eigen::Vector3f(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.f, 1 - u1)));
      }
      return wi->z() > 0;
    }

   private:
    const Bsdf& b_;
    Eigen::Vector3f wo_;
    float ps_ = 0;
    Eigen::Vector3f diffuse_ = Eigen::Vector3f::Zero();
    float g1_o_ = 0;
  };

  Eigen::Vector3f EvalPdf(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, float* pdf) const {
    return View(*this, wo).EvalPdf(wi, pdf);
  }

  float Pdf(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    if (wo.z() <= 0 || wi.z() <= 0) return 0;
    const float ps = SpecularProbability(wo);
    const Eigen::Vector3f h = (wo + wi).normalized();
    const float pdf_spec = D(h.z()) * h.z() / (4 * std::abs(wo.dot(h)));
    const float pdf_diff = wi.z() / std::numbers::pi_v<float>;
    return ps * pdf_spec + (1 - ps) * pdf_diff;
  }

  // Samples wi from (u0, u1, u2); returns false when the sample is below the surface. The pdf
  // of the sample is Pdf(wo, wi) (or EvalPdf's); *pdf is set to it.
  bool Sample(const Eigen::Vector3f& wo, float u0, float u1, float u2, Eigen::Vector3f* wi,
              float* pdf) const {
    if (!SampleDirection(wo, u0, u1, u2, wi)) return false;
    *pdf = Pdf(wo, *wi);
    return *pdf > 0;
  }

  // The direction of Sample without its pdf (for callers that get it from EvalPdf).
  bool SampleDirection(const Eigen::Vector3f& wo, float u0, float u1, float u2,
                       Eigen::Vector3f* wi) const {
    return View(*this, wo).SampleDirection(u0, u1, u2, wi);
  }

  const BsdfParams& params() const { return p_; }

 private:
  float SpecularProbability(const Eigen::Vector3f& wo) const {
    const float spec = Luminance(Schlick(std::abs(wo.z())));
    if (spec <= 0) return 0.f;  // no specular lobe: pure Lambertian
    const float diff = DiffuseWeight(wo) * Luminance(p_.base_color);
    return std::clamp(spec / std::max(1e-6f, spec + diff), 0.05f, 0.95f);
  }
  float D(float cos_h) const {
    const float a2 = alpha_ * alpha_;
    const float t = cos_h * cos_h * (a2 - 1) + 1;
    return a2 / (std::numbers::pi_v<float> * t * t);
  }
  float G1(float cos_v) const {
    const float a2 = alpha_ * alpha_;
    return 2 * cos_v / (cos_v + std::sqrt(a2 + (1 - a2) * cos_v * cos_v));
  }
  // Schlick's Fresnel with the grazing value F90 = min(1, 50 F0), so that specular = 0 means no
  // specular lobe at all (a pure Lambertian surface).
  static float SchlickScalar(float f0, float cos_t) {
    const float m = std::clamp(1 - cos_t, 0.f, 1.f);
    const float f90 = std::min(1.f, 50.f * f0);
    return f0 + (f90 - f0) * m * m * m * m * m;
  }
  Eigen::Vector3f Schlick(float cos_t) const {
    const float m = std::clamp(1 - cos_t, 0.f, 1.f);
    const float m5 = m * m * m * m * m;
    const float f90 = std::min(1.f, 50.f * Luminance(f0_));
    return f0_ + (Eigen::Vector3f::Constant(f90) - f0_) * m5;
  }

  BsdfParams p_;
  float alpha_;
  Eigen::Vector3f f0_;
};

}  // namespace cad2skill::render
