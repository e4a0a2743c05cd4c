#pragma once
// Small reference-particle tables (a second to compute) for GPU tests that need LUT textures
// but not their accuracy.
#include "lut/cloud_luts.hpp"
#include "lut/optical_depth.hpp"
#include "lut/scattering.hpp"

namespace cumulus::test {

inline lut::CloudLutTables smallCloudTables() {
  lut::CloudLutTables t;
  lut::ParticleSettings p;
  p.volumeSize = 24;
  t.opticalDepth = lut::computeOpticalDepth(lut::makeDensityVolume(p), {8, 16, 8, 16}, 32);
  lut::ScatteringSettings s;
  s.lutSize = {8, 16, 8, 4};
  s.fieldRadius = 8;
  s.fieldZenith = 12;
  s.dirZenith = 12;
  s.dirAzimuth = 12;
  s.maxOrders = 6;
  t.scattering = lut::computeScattering(s);
  return t;
}

}  // namespace cumulus::test
