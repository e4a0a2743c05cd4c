#pragma once
// Single- and multiple-scattering LUTs of the homogeneous reference sphere (albedo 1, light
// from +Z, i.e. sunlight travelling along -Z, irradiance 1), after Yusov (2014) section 4.
//
// LUT axes (4D, see shaders/lib/particle.glsl, scatLut*): start point zenith from the light
// axis [0, pi], view azimuth in the start point's tangent frame [0, pi] (mirror symmetry), view
// angle from the inward normal [0, pi/2], density level (optical radius sigma_t R =
// minOpticalRadius * 2^level). Values: radiance leaving the start point towards the camera,
// per unit sun irradiance; single scattering without its phase function (applied at run time),
// multiple scattering (orders >= 2) complete.
//
// Method: the radiance field inside the sphere is axially symmetric about the light axis, so it
// is stored for points in the x-z half-plane, (radius, zenith) x a grid of global directions
// (zenith from +Z, azimuth in [0, pi]). Order by order: gather (a fixed, energy-normalised
// phase matrix over the direction grid, the same for every point) then transport (march each
// cell's ray upstream through the sphere, looking the source up with trilinear interpolation).
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "shared/cloud_lut_constants.h"

namespace cumulus::lut {

enum class PhaseModel { HenyeyGreenstein, CornetteShanks };
const char* toString(PhaseModel m);

struct ScatteringSettings {
  // start zenith, view azimuth, view zenith, density levels
  glm::ivec4 lutSize{SCAT_START_ZENITH, SCAT_VIEW_AZIMUTH, SCAT_VIEW_ZENITH, SCAT_DENSITY};
  double minOpticalRadius = SCAT_MIN_OPTICAL_RADIUS;
  PhaseModel phase = PhaseModel::HenyeyGreenstein;
  double gSun = 0.9;     // first scattering of sunlight (applied at run time for single scattering)
  double gGather = 0.7;  // every later scattering
  int maxOrders = 18;    // orders computed one by one
  // After the last computed order, the remaining orders are summed as a geometric series with
  // the measured ratio of the last two (the field's shape has converged by then); 0 disables.
  bool extrapolateTail = true;
  // Discretisation of the volume field (errors against finer settings: see the README's
  // "Reference-particle LUTs" section and LutScattering.* tests).
  int fieldRadius = 24, fieldZenith = 32, dirZenith = 24, dirAzimuth = 24;
  int transportSteps = 20;
  // Single scattering is integrated exactly in e^(-sigma t) but its e^(-sigma s) factor (the
  // sun's path) varies along the ray; 48 segments keep it within 0.5 % of a 20000-point rule.
  int singleScatteringSteps = 48;
};

struct ScatteringReport {
  struct Level {
    double opticalRadius = 0.0;
    std::vector<double> order_ms;  // wall time of each computed order (order 2 first)
    std::vector<double> orderPower; // relative power of each order's source
    double tailRatio = 0.0;        // ratio used for the tail (0: no tail)
    double total_ms = 0.0;
  };
  std::vector<Level> levels;
  double wall_ms = 0.0;
};

struct ScatteringLuts {
  glm::ivec4 size{0};
  double minOpticalRadius = 0.0;  // of level 0; level k has minOpticalRadius * 2^k
  std::vector<float> single, multiple;  // index ((level * nvz + vz) * nva + va) * nsz + sz
  ScatteringReport report;
  size_t index(int sz, int va, int vz, int level) const {
    return ((size_t(level) * size.z + vz) * size.y + va) * size_t(size.x) + sz;
  }
  // (single, multiple) by quadrilinear interpolation at normalised (x, y, z) and a continuous
  // level, every axis clamped to its texel centres, with the thin-limit scaling below level 0:
  // the CPU counterpart of the GPU's sampleScattering().
  glm::dvec2 interpolate(glm::dvec3 unit, double level) const;
};

ScatteringLuts computeScattering(const ScatteringSettings& settings);

// Single-scattering integral without the phase: radiance propagating along unit `omega` at
// point x of the unit sphere of extinction sigma, from sunlight (irradiance 1, from +Z)
// scattered once, divided by the phase function. `steps` quadratic segments.
double singleScatteringNoPhase(double sigma, const glm::dvec3& x, const glm::dvec3& omega, int steps);

// The phase function of the settings' model with asymmetry g.
double phase(PhaseModel m, double g, double cosTheta);

}  // namespace cumulus::lut
