#pragma once
// The reference particle: a unit sphere of density in [0, 1], sampled on a cube grid.
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "common/result.hpp"

namespace cumulus::lut {

enum class DensityStyle {
  MetaballNoise,   // soft metaball kernel (1 - r^2)^2 modulated by fBm (default)
  ThresholdNoise,  // fBm above a threshold, faded out towards the surface
  Pyroclastic,     // a solid ball whose radius is displaced by fBm
};
const char* toString(DensityStyle style);
Result<DensityStyle> parseDensityStyle(const std::string& name);

struct ParticleSettings {
  uint64_t seed = 1;
  DensityStyle style = DensityStyle::MetaballNoise;
  int noisePeriod = 4;   // lattice cells of the base octave across the particle's [-1, 1] box
  int noiseOctaves = 4;
  int volumeSize = 64;   // grid points per axis
};

// Density at a point of the particle frame (|p| <= 1 inside), evaluated analytically.
double particleDensity(const ParticleSettings& s, glm::dvec3 p);

struct DensityVolume {
  int size = 0;               // grid points per axis over [-1, 1]^3, cell-centred
  std::vector<float> values;  // x fastest
  // Trilinear interpolation; 0 outside the box.
  double sample(glm::dvec3 p) const;
};

DensityVolume makeDensityVolume(const ParticleSettings& s);

}  // namespace cumulus::lut
