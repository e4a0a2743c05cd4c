#pragma once
// Seeded, tileable 3D gradient noise and fBm. Deterministic: the same seed gives the same values
// on every platform (integer hashing and a fixed PRNG, no std:: distributions, whose results
// are implementation-defined).
#include <array>
#include <cstdint>

#include <glm/glm.hpp>

namespace cumulus::lut {

// PCG32 (O'Neill 2014), XSH-RR output.
class Pcg32 {
 public:
  explicit Pcg32(uint64_t seed, uint64_t stream = 0x9e3779b97f4a7c15ull) : inc_((stream << 1u) | 1u) {
    next();
    state_ += seed;
    next();
  }
  uint32_t next() {
    const uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  double uniform() { return next() * (1.0 / 4294967296.0); }  // [0, 1)

 private:
  uint64_t state_ = 0;
  uint64_t inc_;
};

class TileableNoise {
 public:
  explicit TileableNoise(uint64_t seed);
  // Gradient noise in about [-1, 1], periodic with integer period `period` on every axis.
  double noise(glm::dvec3 p, int period) const;
  // Sum of `octaves` octaves, frequency x2 and amplitude x0.5 per octave, normalised to [0, 1]
  // (0.5 on average). Periodic with `basePeriod` in units of p.
  double fbm01(glm::dvec3 p, int basePeriod, int octaves) const;

 private:
  std::array<uint16_t, 512> perm_{};
};

}  // namespace cumulus::lut
