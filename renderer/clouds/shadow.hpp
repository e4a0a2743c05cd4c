#pragma once
// The clouds' shadow in the air, for light shafts: a light-space map of how much sunlight the
// particles let through along each sun ray near the camera (computed on the CPU, like the
// light-occlusion walk, from the same particles).
#include <vector>

#include <glm/glm.hpp>

#include "lut/cloud_lut_gpu.hpp"

namespace cumulus::clouds {

struct SunShadowMap {
  int size = 0;
  double texel_m = 0.0;
  glm::dvec3 axisU{1.0, 0.0, 0.0}, axisV{0.0, 0.0, 1.0};  // unit, orthogonal to the sun direction
  glm::dvec2 origin_m{0.0};  // (u, v) of texel (0, 0)'s corner, camera-relative
  // Per texel: transmittance along the sun ray through the texel centre, and the span of that
  // ray (coordinate along toSun, camera-relative, km) that the particles occupy: a point below
  // the span sees the whole transmittance, one above it the full sun.
  std::vector<glm::vec4> texels;  // (transmittance, low_km, high_km, 0)
};

// `particles` camera-relative (buildParticles); the map is `size` texels of `texel_m` centred on
// the camera, snapped to world multiples of the texel (cameraPosition_m) so it does not shimmer.
SunShadowMap computeSunShadowMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                 glm::dvec3 cameraPosition_m, int size, double texel_m);

}  // namespace cumulus::clouds
