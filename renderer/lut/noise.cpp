#include "lut/noise.hpp"

#include <algorithm>
#include <cmath>

namespace cumulus::lut {
namespace {
// The 12 edge directions of a cube (Perlin 2002): no axis bias, cheap dot products.
constexpr double kGrad[12][3] = {{1, 1, 0}, {-1, 1, 0}, {1, -1, 0}, {-1, -1, 0}, {1, 0, 1}, {-1, 0, 1},
                                 {1, 0, -1}, {-1, 0, -1}, {0, 1, 1}, {0, -1, 1}, {0, 1, -1}, {0, -1, -1}};
double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
int wrap(int i, int period) {
  const int m = i % period;
  return m < 0 ? m + period : m;
}
}  // namespace

TileableNoise::TileableNoise(uint64_t seed) {
  std::array<uint16_t, 256> p{};
  for (int i = 0; i < 256; ++i) p[size_t(i)] = uint16_t(i);
  Pcg32 rng(seed);
  for (int i = 255; i > 0; --i) {  // Fisher-Yates with the fixed PRNG
    const int j = int(rng.next() % uint32_t(i + 1));
    std::swap(p[size_t(i)], p[size_t(j)]);
  }
  for (int i = 0; i < 512; ++i) perm_[size_t(i)] = p[size_t(i & 255)];
}

double TileableNoise::noise(glm::dvec3 p, int period) const {
  const glm::dvec3 f = glm::floor(p);
  const glm::dvec3 t = p - f;
  const int x0 = int(f.x), y0 = int(f.y), z0 = int(f.z);
  auto gradDot = [&](int dx, int dy, int dz) {
    // Lattice coordinates wrap at the period, which makes the noise tile. Periods above 256
    // would alias in the permutation; the callers use far smaller ones.
    const int ix = wrap(x0 + dx, period) & 255, iy = wrap(y0 + dy, period) & 255, iz = wrap(z0 + dz, period) & 255;
    const int h = perm_[size_t(perm_[size_t(perm_[size_t(ix)] + iy)] + iz)] % 12;
    return kGrad[h][0] * (t.x - dx) + kGrad[h][1] * (t.y - dy) + kGrad[h][2] * (t.z - dz);
  };
  const double u = fade(t.x), v = fade(t.y), w = fade(t.z);
  auto lerp = [](double a, double b, double s) { return a + (b - a) * s; };
  const double x00 = lerp(gradDot(0, 0, 0), gradDot(1, 0, 0), u);
  const double x10 = lerp(gradDot(0, 1, 0), gradDot(1, 1, 0), u);
  const double x01 = lerp(gradDot(0, 0, 1), gradDot(1, 0, 1), u);
  const double x11 = lerp(gradDot(0, 1, 1), gradDot(1, 1, 1), u);
  return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
}

double TileableNoise::fbm01(glm::dvec3 p, int basePeriod, int octaves) const {
  double sum = 0.0, amplitude = 1.0, norm = 0.0;
  int period = basePeriod;
  glm::dvec3 q = p;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * noise(q, period);
    norm += amplitude;
    amplitude *= 0.5;
    q *= 2.0;
    period *= 2;
  }
  return std::clamp(0.5 + 0.5 * sum / norm * 1.4, 0.0, 1.0);  // 1.4: gradient noise rarely exceeds +-0.7
}

}  // namespace cumulus::lut
