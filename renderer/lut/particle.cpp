#include "lut/particle.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "common/parallel.hpp"
#include "lut/noise.hpp"

namespace cumulus::lut {

const char* toString(DensityStyle style) {
  switch (style) {
    case DensityStyle::MetaballNoise: return "metaball-noise";
    case DensityStyle::ThresholdNoise: return "threshold-noise";
    case DensityStyle::Pyroclastic: return "pyroclastic";
  }
  return "?";
}

Result<DensityStyle> parseDensityStyle(const std::string& name) {
  for (DensityStyle s : {DensityStyle::MetaballNoise, DensityStyle::ThresholdNoise, DensityStyle::Pyroclastic})
    if (name == toString(s)) return s;
  return makeError(ErrorKind::InvalidArgument,
                   "unknown density style '" + name + "' (metaball-noise, threshold-noise, pyroclastic)");
}

namespace {
double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double densityWith(const TileableNoise& noise, const ParticleSettings& s, glm::dvec3 p) {
  const double r = glm::length(p);
  if (r >= 1.0) return 0.0;
  // Noise coordinates: the [-1, 1] box spans noisePeriod lattice cells, so the pattern tiles
  // with the box (a particle copied next to itself shows no seam in its noise).
  const glm::dvec3 q = (p + 1.0) * (0.5 * s.noisePeriod);
  const double n = noise.fbm01(q, s.noisePeriod, s.noiseOctaves);
  switch (s.style) {
    case DensityStyle::MetaballNoise: {
      const double k = (1.0 - r * r) * (1.0 - r * r);
      return std::clamp(k * (0.4 + 1.2 * n), 0.0, 1.0);
    }
    case DensityStyle::ThresholdNoise:
      return smoothstep(0.45, 0.65, n) * smoothstep(1.0, 0.8, r);
    case DensityStyle::Pyroclastic: {
      const double radius = 0.65 + 0.3 * n;
      return smoothstep(radius + 0.04, radius - 0.04, r);
    }
  }
  return 0.0;
}
}  // namespace

double particleDensity(const ParticleSettings& s, glm::dvec3 p) {
  const TileableNoise noise(s.seed);
  return densityWith(noise, s, p);
}

DensityVolume makeDensityVolume(const ParticleSettings& s) {
  const TileableNoise noise(s.seed);
  DensityVolume v;
  v.size = s.volumeSize;
  v.values.assign(size_t(v.size) * v.size * v.size, 0.0f);
  parallelFor(v.size, [&](int z) {
    for (int y = 0; y < v.size; ++y)
      for (int x = 0; x < v.size; ++x) {
        const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / double(v.size) * 2.0 - 1.0;
        v.values[(size_t(z) * v.size + y) * v.size + x] = float(densityWith(noise, s, p));
      }
  });
  return v;
}

double DensityVolume::sample(glm::dvec3 p) const {
  const glm::dvec3 t = (p + 1.0) * (0.5 * size) - 0.5;
  const glm::dvec3 f = glm::floor(t);
  const glm::dvec3 w = t - f;
  const int x0 = int(f.x), y0 = int(f.y), z0 = int(f.z);
  auto at = [&](int x, int y, int z) -> double {
    x = std::clamp(x, 0, size - 1);
    y = std::clamp(y, 0, size - 1);
    z = std::clamp(z, 0, size - 1);
    return values[(size_t(z) * size + y) * size + x];
  };
  if (t.x < -0.5 || t.y < -0.5 || t.z < -0.5 || t.x > size - 0.5 || t.y > size - 0.5 || t.z > size - 0.5) return 0.0;
  double c = 0.0;
  for (int i = 0; i < 8; ++i) {
    const int dx = i & 1, dy = (i >> 1) & 1, dz = (i >> 2) & 1;
    c += at(x0 + dx, y0 + dy, z0 + dz) * (dx ? w.x : 1.0 - w.x) * (dy ? w.y : 1.0 - w.y) * (dz ? w.z : 1.0 - w.z);
  }
  return c;
}

}  // namespace cumulus::lut
