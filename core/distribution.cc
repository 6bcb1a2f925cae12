#include "core/distribution.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill {

Distribution Distribution::Constant(double value) {
  Distribution d;
  d.kind_ = Kind::kConstant;
  d.params_ = {value};
  return d;
}

Distribution Distribution::Uniform(double lo, double hi) {
  if (!(lo <= hi))
    throw Error(fmt::format("uniform: lower bound {} is above upper bound {}", lo, hi));
  Distribution d;
  d.kind_ = Kind::kUniform;
  d.params_ = {lo, hi};
  return d;
}

Distribution Distribution::Normal(double mean, double stddev, double clamp_lo, double clamp_hi) {
  if (!(stddev >= 0)) throw Error(fmt::format("normal: standard deviation {} is negative", stddev));
  Distribution d;
  d.kind_ = Kind::kNormal;
  d.params_ = {mean, stddev, clamp_lo, clamp_hi};
  return d;
}

Distribution Distribution::Choice(std::vector<double> values) {
  if (values.empty()) throw Error("choice: needs at least one value");
  Distribution d;
  d.kind_ = Kind::kChoice;
  d.params_ = std::move(values);
  return d;
}

Distribution Distribution::Integers(std::int64_t lo, std::int64_t hi) {
  if (lo > hi) throw Error(fmt::format("integers: lower bound {} is above upper bound {}", lo, hi));
  Distribution d;
  d.kind_ = Kind::kIntegers;
  d.params_ = {static_cast<double>(lo), static_cast<double>(hi)};
  return d;
}

double Distribution::Sample(Rng& rng) const {
  // Two 64-bit draws per sample whatever the kind, so that changing one parameter's kind does
  // not shift the values every later parameter draws.
  const double u1 = rng.Uniform();
  const double u2 = rng.Uniform();
  switch (kind_) {
    case Kind::kConstant:
      return params_[0];
    case Kind::kUniform:
      return params_[0] + (params_[1] - params_[0]) * u1;
    case Kind::kNormal: {
      const double z = std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * std::numbers::pi * u2);
      return std::clamp(params_[0] + params_[1] * z, params_[2], params_[3]);
    }
    case Kind::kChoice: {
      const auto n = params_.size();
      const auto i = std::min(n - 1, static_cast<std::size_t>(u1 * static_cast<double>(n)));
      return params_[i];
    }
    case Kind::kIntegers: {
      const double span = params_[1] - params_[0] + 1.0;
      return std::min(params_[1], params_[0] + std::floor(u1 * span));
    }
  }
  return params_[0];
}

double Distribution::Min() const {
  switch (kind_) {
    case Kind::kNormal:
      return params_[2];
    case Kind::kChoice:
      return *std::min_element(params_.begin(), params_.end());
    default:
      return params_[0];
  }
}

double Distribution::Max() const {
  switch (kind_) {
    case Kind::kConstant:
      return params_[0];
    case Kind::kNormal:
      return params_[3];
    case Kind::kChoice:
      return *std::max_element(params_.begin(), params_.end());
    default:
      return params_[1];
  }
}

std::string Distribution::ToString() const {
  switch (kind_) {
    case Kind::kConstant:
      return fmt::format("{}", params_[0]);
    case Kind::kUniform:
      return fmt::format("{{uniform: [{}, {}]}}", params_[0], params_[1]);
    case Kind::kNormal:
      return fmt::format("{{normal: [{}, {}]}}", params_[0], params_[1]);
    case Kind::kIntegers:
      return fmt::format("{{integers: [{}, {}]}}", params_[0], params_[1]);
    case Kind::kChoice:
      return fmt::format("{{choice: [{}]}}", fmt::join(params_, ", "));
  }
  return "";
}

}  // namespace cad2skill
