// Deterministic random numbers: the same seed gives the same sequence on every platform
// (std::normal_distribution is implementation-defined, so it is not used).
#pragma once

#include <cstdint>

namespace vcm::sim {

class Rng {
 public:
  explicit Rng(uint64_t seed = 1);
  /// Uniform 64-bit (splitmix64 seeding, xoshiro256** generator).
  uint64_t next_u64();
  /// Uniform in [0, 1).
  double uniform();
  /// Standard normal (Box-Muller).
  double normal();
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  /// An independent stream derived from this one's seed and `stream`.
  Rng split(uint64_t stream) const;

 private:
  uint64_t seed_;
  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace vcm::sim
