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

  // Inline: the path tracer draws a dozen numbers per path vertex.
  std::uint64_t NextU64() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi);
  // Uniform integer in [0, n), n >= 1: Lemire's multiply-and-shift of 32 random bits, unbiased
  // (a rejection, with its one division, only when the low half falls under 2^32 mod n). A
  // stream of its own: not the numbers UniformInt(0, n - 1) draws.
  std::uint32_t UniformBelow(std::uint32_t n) {
    std::uint64_t m = (NextU64() >> 32) * n;
    if (static_cast<std::uint32_t>(m) < n) {
      const std::uint32_t threshold = (0u - n) % n;
      while (static_cast<std::uint32_t>(m) < threshold) m = (NextU64() >> 32) * n;
    }
    return static_cast<std::uint32_t>(m >> 32);
  }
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
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace cad2skill
