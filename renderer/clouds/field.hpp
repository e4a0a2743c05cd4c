#pragma once
// The cloud field of one frame, on the CPU: camera-centred rings of cells on the cloud-layer
// sphere, the coverage field, and the particles the cells spawn, sorted back to front.
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "common/result.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "lut/noise.hpp"

namespace cumulus::clouds {

struct Quality {
  int rings = 5;                  // each ring's cells twice the size of the previous ring's
  double innerCellSize_m = 300.0;
  int cellsPerSide = 16;          // of each ring's square (a multiple of 4)
  int layersPerCell = 2;          // stacked particles per cell
  double cutoffDistance_m = 40000.0;  // particles fade out over the last 20 % of it
  // Cells of the outer rings larger than this are split into up to 4 x 4 sub-cells no larger
  // than it (beyond 4 x 4 they stay larger: high's 6.4 km ring gets 1.6 km), each with its own
  // particles: a cumulus is 1-2 km across whatever its distance, and a particle as wide as a
  // 4.8 km cell but only as tall as the layer reads as a flat lens on the horizon.
  double largestCell_m = 1200.0;
  int downscale = 2;              // particles drawn at 1/downscale of the output resolution (1, 2, 4)
};
Result<Quality> qualityPreset(const std::string& name);  // "draft", "normal", "high"
// An upper bound on any particle's radius (its largest axis) at quality q: of the largest cell
// or sub-cell its rings have (buildParticles).
double largestParticleRadius_m(const Quality& q);

// A coverage map over the world: value 0..1 per texel, row 0 at the north edge (-Z), column 0
// at the west edge (-X), centred on the world origin, extent_m wide (x) and deep (z), repeating
// beyond it.
struct WeatherMap {
  int width = 0, height = 0;
  std::vector<float> values;  // row-major, width * height
  glm::dvec2 extent_m{20000.0, 20000.0};
  double sample(glm::dvec2 xz_m) const;  // bilinear, wrapping
};

// Decodes a weather map from base64 PNG bytes (any PNG: the first channel, 8 or 16 bits, is the
// coverage 0..1). Errors say what is wrong with the image.
Result<WeatherMap> decodeWeatherMap(const std::string& pngBase64, glm::dvec2 extent_m);

// Base extinction of cloud particles (the core of a cloud; its fringe has kEdgeDensity of it in
// field.cpp): times the reference particle's mean chord density 0.45, 0.045 per m, the low end
// of cumulus (~0.05-0.1 per m for 0.5 g/m^3 of liquid water in 10 um droplets), so that a cloud
// one or two particles deep has an optical depth of 20-60 along the sun. Lower values were
// tried while each particle was shaded as an isolated sphere, whose self-shadowing read as rings;
// that is now the cloud's (the multiple-scattering LUT's disc mean, lib/diffusion.glsl).
inline constexpr double kSigmaBase_per_m = 0.1;

struct CloudSettings {
  double coverage = 0.5;           // 0..1: fraction of the sky the coverage field lets through
  double density = 1.0;            // multiplies the particles' extinction
  double baseAltitude_m = 1500.0;  // flat cloud bases
  double thickness_m = 800.0;      // of the layer
  glm::dvec2 wind_mps{5.0, 0.0};   // moves the coverage field: (east, north) in m/s
  double time_s = 0.0;
  uint64_t seed = 1;
  Quality quality;
  double planetRadius_m = 6360e3;
  std::optional<WeatherMap> weatherMap;  // replaces the large-scale procedural field
};

// Coverage in [0, 1] at a horizontal world position (x east, z south): seeded fBm at two
// scales (large cloud groups, single clouds; with a weather map, the map replaces the groups),
// advected by the wind, thresholded so that a fraction ~coverage of the plane is covered.
double coverageAt(const CloudSettings& s, glm::dvec2 xz_m);
// The same field with its noise tables built once: coverageAt() builds them per call, which
// dominated the CPU cost of a frame's thousands of lookups.
struct CoverageSample {
  double coverage;  // 0..1, as coverageAt
  double interior;  // 0 at a cloud's edge rising to 1 inside it (how far above the threshold)
};
class CoverageField {
 public:
  // Keeps a reference to `s` (copying would copy a weather map): `s` must outlive the field.
  explicit CoverageField(const CloudSettings& s) : s_(s), noise_(s.seed) {}
  explicit CoverageField(CloudSettings&&) = delete;
  double at(glm::dvec2 xz_m) const;
  CoverageSample sample(glm::dvec2 xz_m) const;

 private:
  const CloudSettings& s_;
  lut::TileableNoise noise_;
};

// The coverage around the camera on a world-aligned grid (texel centres at integer multiples
// of texel_m plus half, so moving the camera never moves a texel's value), for the distant flat
// layer: `size` x `size` texels, row-major, x east then z south.
struct CoverageGrid {
  int size = 0;
  double texel_m = 0.0;
  glm::dvec2 origin_m{0.0};  // world (x, z) of texel (0, 0)'s outer corner
  std::vector<float> values;
  double mean = 0.0;  // of the values: the layer beyond the grid (clouds/shafts.comp)
};
CoverageGrid coverageGrid(const CloudSettings& s, glm::dvec3 cameraPosition_m, int size, double texel_m);
// The flat layer's vertical optical thickness of one cloud: the particles' extinction x their
// mean chord density x the layer's thickness. Averaged over the sky it is x coverage x the
// fraction of a covered cell's column that particles fill (kFlatFill, heuristic).
double flatLayerOpticalThickness(const CloudSettings& s);
inline constexpr double kFlatFill = 0.5;

// Every particle of the frame for a camera at cameraPosition_m (world), as GPU structs relative
// to the camera, sorted back to front (farthest first; ties by a stable per-particle key).
std::vector<lut::gpu::CloudParticle> buildParticles(const CloudSettings& s, glm::dvec3 cameraPosition_m);

// Light occlusion (Yusov 2014, section 5.2, here on the CPU): particles are binned in an
// orthographic light-space grid of tiles; from each particle's centre a ray towards the sun and
// one away from it cross the other particles of its tile, adding up the optical depth of the
// chords they cut. Both, smoothed over neighbouring particles weighted by their extinction (in
// optical depth, so that a deep column stays deep), are stored: extra.z = depth towards the sun
// (exp(-extra.z) of the direct sunlight reaches the particle), extra.w = depth away from it
// (lib/diffusion.glsl uses both). `toSun` is the unit direction towards the sun.
// The same walk along the vertical gives column.x, column.y: the depth above and below, which
// the skylight and the light from the ground cross.
void computeLightOcclusion(std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun, double tileSize_m);

// The part of the light diffusing through the cloud that a particle's pixels get per unit area of
// the cloud rather than of the sun's beam (slabExitFactor in shaders/lib/diffusion.glsl): from the
// other particles' optical depth along the sun (both ways) and along the vertical, plus the
// particle's own through its centre. computeLightOcclusion stores it in column.w.
double exitFactor(const lut::gpu::CloudParticle& p, glm::dvec3 toSun, double othersAlongSun, double othersVertical);
// The walk for one direction: per particle, the smoothed optical depth of the other particles
// towards `direction` and away from it.
struct ColumnDepths {
  std::vector<double> toward, away;
};
ColumnDepths columnDepths(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 direction, double tileSize_m);
// Mean density of the reference particle along a chord (its metaball kernel times noise),
// used for the occluders' optical depth.
inline constexpr double kMeanChordDensity = 0.45;
// The asymmetry g with which light diffuses between particles (lib/diffusion.glsl): that of the
// droplets of cumulus in visible light, about 0.85 (Hansen & Travis 1974, water clouds).
inline constexpr double kDiffusionAsymmetry = 0.85;

// The fade weight of a particle of ring `ring` whose centre is at horizontal camera-relative
// Chebyshev distance d_m: 1 inside the ring's own band, ramping against the neighbouring rings
// (so that crossing a ring boundary never pops), and to 0 at the cut-off distance.
double ringWeight(const Quality& q, int ring, double chebyshev_m, double distance_m);
// The cut-off part of that weight: 1 to 80 % of the cut-off distance, then down to 0 at it.
double cutoffFade(const Quality& q, double distance_m);

}  // namespace cumulus::clouds
