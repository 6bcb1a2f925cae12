// Random parameters as explicit distributions. In YAML a plain number is a constant;
// `{uniform: [lo, hi]}`, `{normal: [mean, stddev]}`, `{choice: [a, b, ...]}` and
// `{integers: [lo, hi]}` (both inclusive) are the random kinds.
#pragma once

#include <string>
#include <vector>

#include "core/rng.h"

namespace cad2skill {

class Distribution {
 public:
  enum class Kind { kConstant, kUniform, kNormal, kChoice, kIntegers };

  Distribution() = default;
  static Distribution Constant(double value);
  static Distribution Uniform(double lo, double hi);
  // Samples are clamped to [clamp_lo, clamp_hi] (the valid range of the parameter).
  static Distribution Normal(double mean, double stddev, double clamp_lo, double clamp_hi);
  static Distribution Choice(std::vector<double> values);
  static Distribution Integers(std::int64_t lo, std::int64_t hi);

  Kind kind() const { return kind_; }
  // Draws one value. Every kind, a constant included, consumes exactly two 64-bit draws from
  // rng, so that changing one parameter's kind never shifts the draws of the parameters after it.
  double Sample(Rng& rng) const;
  // Smallest and largest value a sample can take.
  double Min() const;
  double Max() const;
  // The YAML form, e.g. "{uniform: [3, 6]}" or "0.5".
  std::string ToString() const;
  const std::vector<double>& params() const { return params_; }

 private:
  Kind kind_ = Kind::kConstant;
  // constant: {v}; uniform: {lo, hi}; normal: {mean, stddev, clamp_lo, clamp_hi};
  // integers: {lo, hi}; choice: the values.
  std::vector<double> params_ = {0.0};
};

}  // namespace cad2skill
