#pragma once
// A Monte Carlo reference of the particle field's light: the same particles the frame draws, as
// ellipsoids cut flat at their bases, filled with the reference particle's density (or
// homogeneous), lit by the sun alone (irradiance 1, no
// air, no sky, no ground), path traced on the CPU in double precision with every order of
// scattering. It checks the renderer's light as a whole (single scattering through the cloud,
// the light diffusing through it, silver linings) where the tests of the parts cannot: the
// particle LUTs are checked against their own references, the blending against a ray march.
//
// The phase functions are the renderer's: the first scattering of sunlight Henyey-Greenstein
// with gSun, every later one with gGather (the reference particle's LUTs make the same split).
// Each camera path is sampled by free flights through the piecewise-constant extinction of the
// ellipsoids' chords along its segments (exact for the homogeneous medium; for the particle
// density a bound, with the medium's share of it kept: delta tracking), and the sun is sampled at
// every scattering (next-event estimation; its transmittance exact in the homogeneous medium, by
// ratio tracking with Russian roulette in the density, unbiased). Same inputs, same bytes: every
// pixel sample's random sequence starts from a hash of the seed, the pixel and the sample.
#include <cstdint>
#include <functional>
#include <vector>

#include <glm/glm.hpp>

#include "lut/cloud_lut_gpu.hpp"
#include "lut/particle.hpp"

namespace cumulus::clouds {

struct FieldReferenceSettings {
  int samplesPerPixel = 16;
  int maxScatterings = 20000;  // a path still in the cloud after this many ends (counted in the report)
  uint64_t seed = 1;
  double gSun = 0.9;
  double gGather = 0.7;
  double cellSize_m = 250.0;  // of the uniform grid the particles are binned in
  // The particles' medium: the reference particle's density (the LUTs' volume, extinction x
  // density, as the shading draws them), or null for homogeneous ellipsoids of extinction x
  // kMeanChordDensity (as the light-occlusion walk and the sun depth map take them).
  const lut::DensityVolume* density = nullptr;
  // The particles' outlines broken into billows as the shading draws them
  // (shaders/lib/silhouette.glsl), made solid: a point of a particle's unit sphere (q) is in
  // the medium where 1 - |q|^2 exceeds the moved rim of the outline's noise at q's direction, at
  // full detail and the narrowest transition's middle. The shading evaluates the noise where a
  // view ray passes closest to the centre, so that a ray is in this solid about where the shading
  // covers it. Needs the density (the homogeneous medium's chords are analytic).
  bool billows = false;
};

// A pinhole camera at the origin (the particles are camera-relative): pixel (x, y) looks along
// forward + right * tanHalfX * (2 (x + 0.5) / width - 1) + up * tanHalfY * (1 - 2 (y + 0.5) / height).
struct FieldReferenceView {
  glm::dvec3 forward{0, 0, -1}, right{1, 0, 0}, up{0, 1, 0};
  double tanHalfX = 1.0, tanHalfY = 1.0;
  int width = 1, height = 1;
};

struct FieldReferenceImage {
  int width = 0, height = 0;
  // Radiance towards the camera per unit solar irradiance, row-major: the first scattering of
  // sunlight (single) and every later one (multiple).
  std::vector<float> single, multiple;
  size_t particles = 0;
  uint64_t paths = 0, truncatedPaths = 0, scatterings = 0;
};

// `progress` (optional) is called with the rows done so far, from any thread.
FieldReferenceImage renderFieldReference(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                         const FieldReferenceView& view, const FieldReferenceSettings& settings,
                                         const std::function<void(int rowsDone)>& progress = {});

}  // namespace cumulus::clouds
