#pragma once
// All precomputed tables of the reference particle, computed once and cached on disk.
#include <string>

#include "common/blob_cache.hpp"
#include "shared/cloud_lut_constants.h"
#include "lut/optical_depth.hpp"
#include "lut/particle.hpp"
#include "lut/scattering.hpp"

namespace cumulus::lut {

struct CloudLutSettings {
  ParticleSettings particle;
  glm::ivec4 odSize{OD_START_ZENITH, OD_START_AZIMUTH, OD_DIR_ZENITH, OD_DIR_AZIMUTH};
  int odSamples = OD_SAMPLES;
  ScatteringSettings scattering;
};

// Bump when the code that computes the tables changes what it produces (the tables are
// computed on the CPU, so unlike the atmosphere's there is no SPIR-V to hash).
inline constexpr uint32_t kCloudLutFormatVersion = 1;

// Hash of every setting that shapes a table, and the format version.
uint64_t cloudLutKey(const CloudLutSettings& settings);

struct CloudLutTables {
  OpticalDepthLut opticalDepth;
  ScatteringLuts scattering;
};

struct CloudLutReport {
  bool computed = false;
  bool loadedFromCache = false;
  std::string cacheWarning;
  double density_ms = 0.0, opticalDepth_ms = 0.0, scattering_ms = 0.0;
  ScatteringReport scattering;
  double wall_ms = 0.0;
};

// Loads the tables of `settings` from `cache` (if given) or computes and stores them.
Result<CloudLutTables> loadOrComputeCloudLuts(const CloudLutSettings& settings, const BlobCache* cache,
                                              CloudLutReport* report);

// The cache payload (exposed for tests).
std::vector<uint8_t> serialize(const CloudLutTables& tables);
Result<CloudLutTables> deserialize(const std::vector<uint8_t>& bytes, const CloudLutSettings& settings);

}  // namespace cumulus::lut
