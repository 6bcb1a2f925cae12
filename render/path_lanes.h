// The path tracer's arithmetic over several paths at once (render/path_tracer.cc keeps the 16
// paths of a packet as structure of arrays and runs its light sampling and BSDF work here, eight
// lanes per step): the BSDF of render/bsdf.h (its View's set-up, EvalPdf and SampleDirection),
// an orthonormal basis, normalization, the power heuristic, and sin and cos by a polynomial.
// GCC vector types of eight floats (one AVX register, two SSE2 ones where the code is compiled
// for the x86-64 baseline), selects instead of branches. Each operation is the IEEE operation
// of the scalar code in its order (no fused multiply-adds: render/CMakeLists.txt), so a lane's
// value depends neither on its neighbours nor on the instruction set.
#pragma once

#include <cstdint>
#include <cstring>
#include <numbers>

#define CAD2SKILL_LANE inline __attribute__((always_inline))

namespace cad2skill::render::lanes {

constexpr int kWidth = 8;
using F = float __attribute__((vector_size(4 * kWidth)));
using I = std::int32_t __attribute__((vector_size(4 * kWidth)));  // masks: -1 (true) or 0

constexpr float kPi = std::numbers::pi_v<float>;

CAD2SKILL_LANE F Splat(float x) {
  F v;
  for (int i = 0; i < kWidth; ++i) v[i] = x;
  return v;
}
CAD2SKILL_LANE F Load(const float* p) {
  F v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
CAD2SKILL_LANE I LoadMask(const std::int32_t* p) {
  I v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
CAD2SKILL_LANE void Store(float* p, F v) { std::memcpy(p, &v, sizeof v); }
CAD2SKILL_LANE void Store(std::int32_t* p, I v) { std::memcpy(p, &v, sizeof v); }
CAD2SKILL_LANE void Store(std::uint32_t* p, I v) { std::memcpy(p, &v, sizeof v); }

CAD2SKILL_LANE F Select(I m, F a, F b) { return m ? a : b; }
CAD2SKILL_LANE I Select(I m, I a, I b) { return m ? a : b; }
// As std::min, std::max and std::clamp (including which argument a NaN gives).
CAD2SKILL_LANE F Min(F a, F b) { return b < a ? b : a; }
CAD2SKILL_LANE F Max(F a, F b) { return a < b ? b : a; }
CAD2SKILL_LANE F Clamp(F v, F lo, F hi) { return v < lo ? lo : (hi < v ? hi : v); }
CAD2SKILL_LANE F Abs(F x) { return (F)((I)x & 0x7fffffff); }
// copysign(1, x).
CAD2SKILL_LANE F SignOf(F x) { return (F)(((I)Splat(1.f)) | ((I)x & (std::int32_t)0x80000000)); }
// Element by element: with -fno-math-errno GCC makes it one sqrtps per register.
CAD2SKILL_LANE F Sqrt(F x) {
  F r;
  for (int i = 0; i < kWidth; ++i) r[i] = __builtin_sqrtf(x[i]);
  return r;
}
CAD2SKILL_LANE bool Any(I m) {
  std::int32_t any = 0;
  for (int i = 0; i < kWidth; ++i) any |= m[i];
  return any != 0;
}

CAD2SKILL_LANE F Luminance(F r, F g, F b) { return 0.2126f * r + 0.7152f * g + 0.0722f * b; }

// sin and cos of x, |x| <= 4 pi: the quadrant by rounding x / (pi / 2), the remainder by
// Cody and Waite's three-part pi / 2, and Cephes' minimax polynomials of sinf and cosf on
// [-pi / 4, pi / 4] (errors about 1e-7).
CAD2SKILL_LANE void SinCos(F x, F* s, F* c) {
  const F fj = x * 0.636619772367581343f;
  const I j = __builtin_convertvector(fj + Select(fj >= 0, Splat(0.5f), Splat(-0.5f)), I);
  const F jf = __builtin_convertvector(j, F);
  F r = x - jf * 1.5703125f;
  r = r - jf * 4.837512969970703125e-4f;
  r = r - jf * 7.54978995489188216e-8f;
  const F r2 = r * r;
  const F sr = r + r * r2 * (-1.6666654611e-1f + r2 * (8.3321608736e-3f + r2 * -1.9515295891e-4f));
  const F cr =
      1.f - 0.5f * r2 +
      r2 * r2 *
          (4.166664568298827e-2f + r2 * (-1.388731625493765e-3f + r2 * 2.443315711809948e-5f));
  const I odd = (j & 1) != 0;
  const F ss = Select(odd, cr, sr), cc = Select(odd, sr, cr);
  *s = Select((j & 2) != 0, -ss, ss);
  *c = Select(((j + 1) & 2) != 0, -cc, cc);
}

// Duff et al. 2017's branchless orthonormal basis (t, b) around the unit n.
CAD2SKILL_LANE void Basis(const F n[3], F t[3], F b[3]) {
  const F sign = SignOf(n[2]);
  const F a = -1.0f / (sign + n[2]);
  const F bb = n[0] * n[1] * a;
  t[0] = 1.0f + sign * n[0] * n[0] * a;
  t[1] = sign * bb;
  t[2] = -sign * n[0];
  b[0] = bb;
  b[1] = sign + n[1] * n[1] * a;
  b[2] = -n[1];
}

CAD2SKILL_LANE F Dot(const F a[3], const F b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// v / |v| as Eigen's normalized() computes it (unchanged when |v| = 0).
CAD2SKILL_LANE void Normalize(F v[3]) {
  const F n2 = Dot(v, v);
  const F n = Sqrt(n2);
  const I ok = n2 > 0;
  for (int c = 0; c < 3; ++c) v[c] = Select(ok, v[c] / n, v[c]);
}

// a v[0] + b v[1] + c v[2] for the frame (v[0], v[1], v[2]) and local coordinates (a, b, c).
CAD2SKILL_LANE void FromLocal(const F t[3], const F b[3], const F n[3], const F l[3], F out[3]) {
  for (int c = 0; c < 3; ++c) out[c] = t[c] * l[0] + b[c] * l[1] + n[c] * l[2];
}
CAD2SKILL_LANE void ToLocal(const F t[3], const F b[3], const F n[3], const F v[3], F out[3]) {
  out[0] = Dot(v, t);
  out[1] = Dot(v, b);
  out[2] = Dot(v, n);
}

CAD2SKILL_LANE F PowerHeuristic(F a, F b) {
  const F a2 = a * a, b2 = b * b;
  return Select(a2 + b2 > 0, a2 / (a2 + b2), Splat(0.f));
}

// Bsdf(params) seen from wo (Bsdf::View): what its evaluations and samples need.
struct View {
  F wo[3];
  F alpha;                               // GGX alpha (roughness^2, at least 1e-3)
  F f0[3], f90;                          // Schlick's normal and grazing reflectance
  F ps;                                  // probability of sampling the specular lobe
  F diffuse[3];                          // the diffuse lobe's value (weight / pi * base colour)
  F g1_o;                                // Smith's G1 of wo
  I Valid() const { return wo[2] > 0; }  // wo above the surface
};

CAD2SKILL_LANE F Pow5(F m) { return m * m * m * m * m; }

CAD2SKILL_LANE F G1(F a2, F cos_v) {
  return 2 * cos_v / (cos_v + Sqrt(a2 + (1 - a2) * cos_v * cos_v));
}

CAD2SKILL_LANE F D(F a2, F cos_h) {
  const F t = cos_h * cos_h * (a2 - 1) + 1;
  return a2 / (kPi * t * t);
}

CAD2SKILL_LANE View MakeView(const F base[3], F roughness, F metallic, F specular, const F wo[3]) {
  View v;
  for (int c = 0; c < 3; ++c) v.wo[c] = wo[c];
  v.alpha = Max(Splat(1e-3f), roughness * roughness);
  const F dielectric = 0.08f * specular;
  for (int c = 0; c < 3; ++c) v.f0[c] = dielectric * (1 - metallic) + base[c] * metallic;
  v.f90 = Min(Splat(1.f), 50.f * Luminance(v.f0[0], v.f0[1], v.f0[2]));
  const I valid = v.Valid();
  const F m5 = Pow5(Clamp(1 - Abs(wo[2]), Splat(0.f), Splat(1.f)));
  // Bsdf::DiffuseWeight: what the dielectric's specular reflection leaves over.
  const F f_scalar = dielectric + (Min(Splat(1.f), 50.f * dielectric) - dielectric) * m5;
  const F weight = (1 - metallic) * (1 - f_scalar);
  // Bsdf::SpecularProbability.
  const F spec = Luminance(v.f0[0] + (v.f90 - v.f0[0]) * m5, v.f0[1] + (v.f90 - v.f0[1]) * m5,
                           v.f0[2] + (v.f90 - v.f0[2]) * m5);
  const F diff = weight * Luminance(base[0], base[1], base[2]);
  const F ps = Clamp(spec / Max(Splat(1e-6f), spec + diff), Splat(0.05f), Splat(0.95f));
  v.ps = Select(valid & (spec > 0), ps, Splat(0.f));
  for (int c = 0; c < 3; ++c) v.diffuse[c] = Select(valid, weight / kPi * base[c], Splat(0.f));
  v.g1_o = Select(valid, G1(v.alpha * v.alpha, wo[2]), Splat(0.f));
  return v;
}

// f(wo, wi) into f[3] and the sampling pdf of wi (Bsdf::View::EvalPdf).
CAD2SKILL_LANE void EvalPdf(const View& v, const F wi[3], F f[3], F* pdf) {
  const I on = v.Valid() & (wi[2] > 0);
  F h[3] = {v.wo[0] + wi[0], v.wo[1] + wi[1], v.wo[2] + wi[2]};
  Normalize(h);
  const F a2 = v.alpha * v.alpha;
  const F d = D(a2, h[2]);
  const F o_h = Abs(Dot(v.wo, h));
  *pdf = Select(on, v.ps * d * h[2] / (4 * o_h) + (1 - v.ps) * wi[2] / kPi, Splat(0.f));
  const F m5 = Pow5(Clamp(1 - o_h, Splat(0.f), Splat(1.f)));
  const F k = d * v.g1_o * G1(a2, wi[2]) / (4 * v.wo[2] * wi[2]);
  const I spec = v.ps > 0;
  for (int c = 0; c < 3; ++c) {
    const F fs = v.diffuse[c] + (v.f0[c] + (v.f90 - v.f0[c]) * m5) * k;
    f[c] = Select(on, Select(spec, fs, v.diffuse[c]), Splat(0.f));
  }
}

// The BSDF's direction sample from (u0, u1, u2) (Bsdf::View::SampleDirection): the mask of the
// lanes whose sample is above the surface (and wo too).
CAD2SKILL_LANE I SampleDirection(const View& v, F u0, F u1, F u2, F wi[3]) {
  F sin_p, cos_p;
  SinCos(2 * kPi * u2, &sin_p, &cos_p);
  // GGX half vector.
  const F a2 = v.alpha * v.alpha;
  const F cos2 = (1 - u1) / (1 + (a2 - 1) * u1);
  const F cos_t = Sqrt(Max(Splat(0.f), cos2));
  const F sin_t = Sqrt(Max(Splat(0.f), 1 - cos2));
  const F h[3] = {sin_t * cos_p, sin_t * sin_p, cos_t};
  const F o_h2 = 2 * Dot(v.wo, h);
  // Cosine-weighted hemisphere.
  const F r = Sqrt(u1);
  const I specular = u0 < v.ps;
  wi[0] = Select(specular, o_h2 * h[0] - v.wo[0], r * cos_p);
  wi[1] = Select(specular, o_h2 * h[1] - v.wo[1], r * sin_p);
  wi[2] = Select(specular, o_h2 * h[2] - v.wo[2], Sqrt(Max(Splat(0.f), 1 - u1)));
  return v.Valid() & (wi[2] > 0);
}

}  // namespace cad2skill::render::lanes
