// Measures the discretisation error of the scattering LUTs: the production settings against
// finer ones (directions, transport steps, field grid), per density level. Not a test (the
// finer run takes minutes); run by hand:  ./build/tests/cumulus_lut_convergence
#include <cmath>
#include <cstdio>

#include "lut/scattering.hpp"

using namespace cumulus::lut;

int main() {
  ScatteringSettings coarse;
  coarse.lutSize = {16, 16, 8, SCAT_DENSITY};  // fewer texels: the field, not the LUT, is compared
  ScatteringSettings fine = coarse;
  fine.dirZenith = fine.dirAzimuth = 36;
  fine.transportSteps = 32;
  fine.fieldRadius = 36;
  fine.fieldZenith = 48;
  std::printf("computing production settings (%dx%d directions, %d steps, %dx%d field)...\n", coarse.dirZenith,
              coarse.dirAzimuth, coarse.transportSteps, coarse.fieldRadius, coarse.fieldZenith);
  const ScatteringLuts a = computeScattering(coarse);
  std::printf("computing finer settings (%dx%d directions, %d steps, %dx%d field)...\n", fine.dirZenith, fine.dirAzimuth,
              fine.transportSteps, fine.fieldRadius, fine.fieldZenith);
  const ScatteringLuts b = computeScattering(fine);
  const size_t per = a.multiple.size() / size_t(coarse.lutSize.w);
  std::printf("multiple scattering, production vs finer (relative to each texel, floor 1e-3 of the level's peak):\n");
  for (int l = 0; l < coarse.lutSize.w; ++l) {
    double peak = 0, maxRel = 0, sumSq = 0, sa = 0, sb = 0;
    for (size_t i = l * per; i < (l + 1) * per; ++i) peak = std::max(peak, double(b.multiple[i]));
    for (size_t i = l * per; i < (l + 1) * per; ++i) {
      const double rel = std::abs(a.multiple[i] - b.multiple[i]) / std::max(double(b.multiple[i]), 1e-3 * peak);
      maxRel = std::max(maxRel, rel);
      sumSq += rel * rel;
      sa += a.multiple[i];
      sb += b.multiple[i];
    }
    std::printf("  optical radius %6.2f: max %.4f  rms %.4f  mean ratio %.4f\n",
                coarse.minOpticalRadius * std::pow(2.0, l), maxRel, std::sqrt(sumSq / per), sa / sb);
  }
  return 0;
}
