#pragma once
// The clouds' shadow in the air, for light shafts: a light-space map of how much sunlight the
// particles let through along each sun ray near the camera (computed on the CPU, like the
// light-occlusion walk, from the same particles).
#include <vector>

#include <glm/glm.hpp>

#include "lut/cloud_lut_gpu.hpp"

namespace cumulus::clouds {

struct Quality;  // clouds/field.hpp

// A light-space grid of square texels across the sun's rays.
struct LightSpaceGrid {
  int size = 0;  // texels per side
  double texel_m = 0.0;
  glm::dvec3 axisU{1.0, 0.0, 0.0}, axisV{0.0, 0.0, 1.0};  // unit, orthogonal to the sun direction (lightSpaceAxes)
  glm::dvec2 origin_m{0.0};  // (u, v) of texel (0, 0)'s corner, camera-relative
};

struct SunShadowMap : LightSpaceGrid {
  // Per texel: transmittance along the sun ray through the texel centre, and the span of that
  // ray (coordinate along toSun, camera-relative, km) that the particles occupy: a point below
  // the span sees the whole transmittance, one above it the full sun.
  std::vector<glm::vec4> texels;  // (transmittance, low_km, high_km, 0)
};

// `particles` camera-relative (buildParticles); the map is `size` texels of `texel_m` centred on
// the camera, snapped to world multiples of the texel (cameraPosition_m) so it does not shimmer.
SunShadowMap computeSunShadowMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                 glm::dvec3 cameraPosition_m, int size, double texel_m);

// The light-space axes both maps use (unit, orthogonal to the sun and to each other): the
// particle shaders read the sun depth map with the shadow map's axes.
void lightSpaceAxes(glm::dvec3 toSun, glm::dvec3* axisU, glm::dvec3* axisV);

// The sun depth map (shaders/lib/sun_depth.glsl): per light-space texel, where along the sun ray
// through its centre the optical depth of the particles from the sun down reaches each knot.
// One texel's two halves: (s_0, s_1, s_2, whole depth) and (s_3, s_4, s_5, the column's bottom),
// coordinates along toSun, camera-relative metres.
struct SunDepthTexel {
  glm::vec4 upper, lower;
};
struct SunDepthMap : LightSpaceGrid {
  // size x 2 size, row-major: the upper halves of the rows, then the lower halves.
  std::vector<glm::vec4> texels;
};

// The sun depth maps the renderer builds (shaders/lib/sun_depth.glsl, sunDepthCascade): the near
// one, 256 texels of 64 m, 16 km around the camera (512 of 32 m drew the same picture at 3-4 x
// the CPU time and upload), and a far one of as many texels, a multiple of 64 m wide, that holds
// every particle of quality q at full weight (farSunDepthTexel_m: 448 m texels at normal quality,
// 384 draft, 704 high). One map of 256 m texels for the whole field read the nearest clouds
// coarser (their correlation with the Monte Carlo reference 0.80 -> 0.72 in the default scene).
constexpr int kSunDepthTexels = 256;
constexpr double kSunDepthTexel_m = 64.0;
double farSunDepthTexel_m(const Quality& q);

// Like computeSunShadowMap (the same snapping); the particles' optical depth is their extinction
// x kMeanChordDensity (as the light-occlusion walk takes it) along the chord of their ellipsoid
// above its flat base (which the walk leaves whole).
SunDepthMap computeSunDepthMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                               glm::dvec3 cameraPosition_m, int size, double texel_m);

// The texels of the image the particle shaders read both maps from (shaders/lib/sun_depth.glsl,
// sunDepthMapFrame): as wide as the maps (which must have as many texels; 1 without either),
// the near map's rows (upper halves, then lower), then the far one's, a missing map's texels
// empty. Empty when the maps' sizes differ.
std::vector<glm::vec4> sunDepthImageTexels(const SunDepthMap* nearMap, const SunDepthMap* farMap);

// The knots of one column from its chords (entry and exit coordinates along the sun, extinction),
// in any order; knots and bottom at -SUN_DEPTH_EMPTY and depth 0 without chords.
struct SunChord {
  double low, high, sigma;
};
SunDepthTexel sunDepthKnots(const std::vector<SunChord>& chords);

}  // namespace cumulus::clouds
