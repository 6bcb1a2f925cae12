// An edge-avoiding a-trous wavelet denoiser (Dammertz et al. 2010, with the variance guidance of
// SVGF): the noisy colour is divided by the albedo, filtered over five levels of a 5x5 B3-spline
// kernel whose weights stop at edges in normal, depth, albedo, instance id and, scaled by each
// pixel's variance, in luminance, then multiplied by the albedo again.
#pragma once

#include "core/image.h"
#include "render/path_tracer.h"

namespace cad2skill::render {

struct DenoiseConfig {
  int levels = 4;
  float sigma_luminance = 1.5f;  // in standard deviations of the pixel's noise
  float sigma_normal = 64.0f;    // exponent on the normals' cosine
  float sigma_depth = 0.02f;     // relative depth difference per level step
  float sigma_albedo = 0.1f;
  float firefly_sigmas = 2.0f;  // 0 turns the firefly clamp off
};

// Seconds spent in each pass (bench_denoise).
struct DenoiseProfile {
  double demodulate_s = 0, firefly_s = 0, variance_s = 0, atrous_s = 0, remodulate_s = 0;
};

// Returns the denoised linear colour (3 channels). Needs color, variance, normal, depth, albedo
// and instance from the same render.
Image<float> Denoise(const RenderResult& r, const DenoiseConfig& config = {},
                     DenoiseProfile* profile = nullptr);

// Peak signal-to-noise ratio (dB) between two linear images after the display transform, over
// all channels.
double Psnr(const Image<float>& a, const Image<float>& b);

}  // namespace cad2skill::render
