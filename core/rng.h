// Seeded random numbers. Every random draw in cad2skill comes from an Rng derived from the
// run's one top-level seed and the indices of the work item (scene, view, stream), never from
// the order in which work happened, so that splitting a run across threads or processes cannot
// change any result. The generators and distributions are written here, not taken from <random>,
// because the standard distributions are implementation-defined and would change bytes between
// standard libraries.
#pragma once

#include <cstdint>
#include <initializer_list>

#include <Eigen/Geometry>

namespace cad2skill {

// What a derived seed is used for, so that e.g. the physics of scene 3 and the lights of scene 3
// draw from independent streams.
enum class RngStream : std::uint64_t {
  kDrop = 1,
  kMaterials = 2,
  kLights = 3,
  kCameras = 4,
  kRender = 5,
  kSplit = 6,
  kDemo = 7,
  kTrain = 8,
};

// SplitMix64 finaliser: a bijective mix of 64 bits.
std::uint64_t Mix64(std::uint64_t x);

// Seed for one work item: a hash of the top-level seed, the stream and the indices.
std::uint64_t DeriveSeed(std::uint64_t seed, RngStream stream,
                         std::initializer_list<std::uint64_t> indices);

// xoshiro256** generator seeded through SplitMix64.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);

  std::uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi);
  // Uniform integer in [lo, hi], both inclusive. Unbiased (rejection sampling).
  std::int64_t UniformInt(std::int64_t lo, std::int64_t hi);
  // Standard normal by the Box-Muller transform (no cached second value: every call draws two
  // uniforms, so the stream position depends only on the number of calls).
  double Normal();
  double Normal(double mean, double stddev);
  // Rotation uniform over SO(3) (Shoemake's method).
  Eigen::Quaterniond UniformRotation();
  // Direction uniform on the unit sphere.
  Eigen::Vector3d UniformDirection();

 private:
  std::uint64_t s_[4];
};

}  // namespace cad2skill
