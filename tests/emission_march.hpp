#pragma once
// Brute-force reference for volume-aware blending: the emission-absorption integral along one
// ray through homogeneous segments (each with extinction sigma per m and a source S, so that
// alone it sends S (1 - e^-tau)), marched in equal steps. Each step is treated as homogeneous
// with its extinction averaged over the step (the exact overlap of the step with every
// segment) and the extinction-weighted source, so a boundary inside a step costs O(step^2),
// not O(step).
#include <algorithm>
#include <cmath>
#include <vector>

namespace cumulus::test {

struct Segment {
  double front_m, back_m, sigma, source;
};

struct MarchResult {
  double radiance = 0.0, transmittance = 1.0;
};

inline MarchResult marchEmissionAbsorption(const std::vector<Segment>& segments, int steps) {
  MarchResult r;
  if (segments.empty()) return r;
  double lo = segments[0].front_m, hi = segments[0].back_m;
  for (const auto& s : segments) lo = std::min(lo, s.front_m), hi = std::max(hi, s.back_m);
  const double dt = (hi - lo) / steps;
  for (int i = 0; i < steps; ++i) {
    const double a = lo + i * dt, b = a + dt;
    double tau = 0.0, emitted = 0.0;  // tau of the step; sum of sigma_i * S_i * overlap_i
    for (const auto& s : segments) {
      const double overlap = std::max(0.0, std::min(b, s.back_m) - std::max(a, s.front_m));
      tau += s.sigma * overlap;
      emitted += s.sigma * s.source * overlap;
    }
    if (tau <= 0.0) continue;
    const double source = emitted / tau;
    r.radiance += r.transmittance * source * (1.0 - std::exp(-tau));
    r.transmittance *= std::exp(-tau);
  }
  return r;
}

}  // namespace cumulus::test
