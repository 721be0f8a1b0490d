#include "vcm/sim/random.hpp"

#include <cmath>

#include "vcm/core/units.hpp"

namespace vcm::sim {
namespace {

// splitmix64 (Steele, Lea, Flood 2014; public-domain reference by S. Vigna): advances *state by
// the golden-ratio increment and returns a well-mixed 64-bit value.
uint64_t splitmix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

constexpr uint64_t rotl(uint64_t x, int k) {
  return (x << k) | (x >> (64 - k));
}

}  // namespace

Rng::Rng(uint64_t seed) : seed_(seed) {
  // xoshiro256** must not start from the all-zero state; splitmix64 never yields four zeros in a
  // row, so every seed (0 included) is valid.
  uint64_t sm = seed;
  for (uint64_t& w : s_) w = splitmix64(&sm);
}

uint64_t Rng::next_u64() {
  // xoshiro256** 1.0 (Blackman and Vigna 2018).
  const uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() {
  // The top 53 bits scaled by 2^-53: every value k/2^53, k in [0, 2^53), equally likely.
  return static_cast<double>(next_u64() >> 11) * 0x1.0p-53;
}

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Box-Muller. u1 in (0, 1] so that log(u1) is finite.
  const double u1 = 1.0 - uniform();
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * kPi * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return r * std::cos(a);
}

Rng Rng::split(uint64_t stream) const {
  // The child's seed mixes the parent's seed and the stream number through two splitmix64
  // rounds, so that neighbouring streams (and neighbouring parent seeds) give unrelated seeds,
  // and split() does not depend on how far this generator has advanced.
  uint64_t sm = seed_;
  const uint64_t a = splitmix64(&sm);
  uint64_t sm2 = a ^ (stream * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL);
  return Rng(splitmix64(&sm2));
}

}  // namespace vcm::sim
