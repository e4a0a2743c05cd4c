// Reference-particle tables: noise and density, the optical-depth LUT and its 4D packing, the
// single- and multiple-scattering LUTs (energy conservation, closed-form single scattering, an
// independent Monte Carlo path tracer), and their cache.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

#include <glm/gtc/packing.hpp>

#include "lut/cloud_luts.hpp"
#include "lut/noise.hpp"
#include "lut/particle_lib.hpp"

namespace cumulus::lut {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ------------------------------------------------------------------ noise and density
TEST(Noise, SameSeedSameValuesOtherSeedOtherValues) {
  const TileableNoise a(7), b(7), c(8);
  double diff = 0.0;
  for (int i = 0; i < 100; ++i) {
    const glm::dvec3 p(i * 0.37, i * 0.11 + 0.5, i * 0.23);
    EXPECT_EQ(a.noise(p, 8), b.noise(p, 8));
    diff += std::abs(a.noise(p, 8) - c.noise(p, 8));
  }
  EXPECT_GT(diff, 1.0);
}

TEST(Noise, TilesWithItsPeriod) {
  const TileableNoise n(3);
  for (int i = 0; i < 50; ++i) {
    const glm::dvec3 p(i * 0.173, i * 0.311, i * 0.057);
    EXPECT_NEAR(n.fbm01(p, 4, 4), n.fbm01(p + glm::dvec3(4, 0, 0), 4, 4), 1e-12);
    EXPECT_NEAR(n.fbm01(p, 4, 4), n.fbm01(p + glm::dvec3(0, -4, 8), 4, 4), 1e-12);
    const double f = n.fbm01(p, 4, 4);
    EXPECT_GE(f, 0.0);
    EXPECT_LE(f, 1.0);
  }
}

TEST(Density, DeterministicBytesAndStylesDiffer) {
  ParticleSettings s;
  s.volumeSize = 24;
  const DensityVolume a = makeDensityVolume(s), b = makeDensityVolume(s);
  EXPECT_EQ(a.values, b.values);  // same seed, same bytes (threads or not)
  ParticleSettings other = s;
  other.seed = 2;
  EXPECT_NE(makeDensityVolume(other).values, a.values);
  for (DensityStyle style : {DensityStyle::MetaballNoise, DensityStyle::ThresholdNoise, DensityStyle::Pyroclastic}) {
    ParticleSettings st = s;
    st.style = style;
    EXPECT_EQ(particleDensity(st, {0.7, 0.8, 0.0}), 0.0) << "zero outside the unit sphere";
    double inside = 0.0;
    for (int i = 0; i < 64; ++i) inside += particleDensity(st, glm::dvec3(std::cos(i), std::sin(i), std::cos(2 * i)) * 0.3);
    EXPECT_GT(inside, 0.5) << toString(style) << " has density inside";
    EXPECT_TRUE(parseDensityStyle(toString(style)).ok());
  }
  EXPECT_FALSE(parseDensityStyle("fluffy").ok());
}

// ------------------------------------------------------------------ optical depth
DensityVolume constantVolume(int n, float value) {
  DensityVolume v;
  v.size = n;
  v.values.assign(size_t(n) * n * n, value);
  return v;
}

TEST(OpticalDepth, RayParameterisationRoundTrips) {
  for (double a : {0.3, 1.2, 2.9})
    for (double b : {0.1, 3.0, 6.0})
      for (double c : {0.05, 0.8, 1.5})
        for (double d : {0.2, 2.5, 5.9}) {
          const glm::dvec3 p = ref::unitSphereDirection(a, b);
          const glm::dvec3 dir = ref::odRayDirection(a, b, c, d);
          EXPECT_NEAR(glm::length(dir), 1.0, 1e-12);
          EXPECT_LT(glm::dot(dir, p), 0.0) << "the ray enters the sphere";
          const glm::dvec4 back = ref::odAnglesFromRay(p, dir);
          EXPECT_NEAR(back.x, a, 1e-9);
          EXPECT_NEAR(back.y, b, 1e-9);
          EXPECT_NEAR(back.z, c, 1e-9);
          EXPECT_NEAR(back.w, d, 1e-9);
        }
}

TEST(OpticalDepth, ConstantDensityGivesItsValueAndNoEmptyStart) {
  const OpticalDepthLut lut = computeOpticalDepth(constantVolume(8, 0.5f), {4, 8, 4, 8}, 32);
  for (const glm::vec2& t : lut.texels) {
    EXPECT_NEAR(t.x, 0.5f, 1e-4f);
    EXPECT_EQ(t.y, 0.0f);
  }
}

TEST(OpticalDepth, HalfSpaceDensityMatchesChordGeometry) {
  // Density 1 for y > 0, 0 below: the mean density along a chord is the fraction of it above
  // the plane, known in closed form; trilinear smearing of the step over one voxel (1/32 of the
  // box) and 256 samples bound the difference.
  DensityVolume v = constantVolume(64, 0.0f);
  for (int z = 0; z < 64; ++z)
    for (int y = 32; y < 64; ++y)
      for (int x = 0; x < 64; ++x) v.values[(size_t(z) * 64 + y) * 64 + x] = 1.0f;
  const glm::ivec4 size{8, 8, 6, 8};
  const OpticalDepthLut lut = computeOpticalDepth(v, size, 256);
  constexpr double kStepSmearTolerance = 0.03;
  for (int d = 0; d < size.w; ++d)
    for (int c = 0; c < size.z; ++c)
      for (int b = 0; b < size.y; ++b)
        for (int a = 0; a < size.x; ++a) {
          const glm::dvec4 ang = ref::odTexelAngles(glm::ivec4(a, b, c, d), size);
          const glm::dvec3 p = ref::unitSphereDirection(ang.x, ang.y);
          const glm::dvec3 dir = ref::odRayDirection(ang.x, ang.y, ang.z, ang.w);
          const double L = 2.0 * std::cos(ang.z);
          // Part of [0, L] where p.y + t dir.y > 0.
          double above;
          if (std::abs(dir.y) < 1e-12) above = p.y > 0 ? L : 0.0;
          else {
            const double t0 = -p.y / dir.y;
            above = dir.y > 0 ? L - std::clamp(t0, 0.0, L) : std::clamp(t0, 0.0, L);
          }
          EXPECT_NEAR(lut.texels[lut.index(a, b, c, d)].x, above / L, kStepSmearTolerance);
        }
}

TEST(OpticalDepth, SamplesAreConvergedOnTheReferenceParticle) {
  // OD_SAMPLES against 8x as many, on the default particle: the mean density moves by less
  // than kSampleTolerance (of the 0..1 range).
  ParticleSettings s;
  const DensityVolume v = makeDensityVolume(s);
  const glm::ivec4 size{8, 16, 8, 16};
  const OpticalDepthLut a = computeOpticalDepth(v, size, OD_SAMPLES), b = computeOpticalDepth(v, size, 8 * OD_SAMPLES);
  double worst = 0.0;
  for (size_t i = 0; i < a.texels.size(); ++i) worst = std::max(worst, double(std::abs(a.texels[i].x - b.texels[i].x)));
  constexpr double kSampleTolerance = 5e-3;
  EXPECT_LT(worst, kSampleTolerance);
  std::printf("optical depth: %d vs %d samples differ by at most %.2g\n", OD_SAMPLES, 8 * OD_SAMPLES, worst);
}

// The table at its reference size (shared/cloud_lut_constants.h), interpolated as the GPU reads
// it, against the chord's mean density marched directly (512 samples, double precision) for
// random rays through the default particle: the table's resolution error, in the density's 0..1
// range and relative to the chord's own mean where that is over 0.05. Measured (17 December
// 2026; RMS, 99th percentile and maximum of the absolute error, RMS relative): 32 x 64 x 32 x 64:
// 0.0006, 0.0024, 0.0043, 0.52 %; 24 x 48 x 24 x 48: 0.0010, 0.0039, 0.0069, 0.84 %; 16 x 32 x
// 16 x 32: 0.0019, 0.0069, 0.0154, 1.63 % (the reference size now). The tolerances leave ~25 %
// above the reference size's figures: a coarser table, or an interpolation that misses its
// texels, exceeds them.
TEST(OpticalDepth, TheReferenceSizeInterpolatesTheChordsMeanDensity) {
  constexpr double kRmsTolerance = 0.0024, kP99Tolerance = 0.0087, kRelativeRmsTolerance = 0.0205;
  const DensityVolume v = makeDensityVolume(ParticleSettings{});
  const glm::ivec4 size{OD_START_ZENITH, OD_START_AZIMUTH, OD_DIR_ZENITH, OD_DIR_AZIMUTH};
  const OpticalDepthLut lut = computeOpticalDepth(v, size, OD_SAMPLES);
  std::mt19937 rng(2026);
  std::normal_distribution<double> g;
  std::vector<double> errors;
  double sumSq = 0.0, sumRelSq = 0.0;
  int relCount = 0;
  const int rays = 4000;
  for (int i = 0; i < rays; ++i) {
    const glm::dvec3 start = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    glm::dvec3 dir = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    if (glm::dot(dir, start) > 0.0) dir = -dir;  // into the sphere
    const double chord = -2.0 * glm::dot(start, dir);
    if (chord < 1e-3) continue;
    constexpr int kSteps = 512;
    double direct = 0.0;
    for (int k = 0; k < kSteps; ++k) direct += v.sample(start + dir * ((k + 0.5) * chord / kSteps));
    direct /= kSteps;
    const double table = lut.interpolate(ref::odUnitFromAngles(ref::odAnglesFromRay(start, dir))).x;
    const double e = table - direct;
    errors.push_back(std::abs(e));
    sumSq += e * e;
    if (direct > 0.05) {
      sumRelSq += (e / direct) * (e / direct);
      ++relCount;
    }
  }
  std::sort(errors.begin(), errors.end());
  const double rms = std::sqrt(sumSq / double(errors.size())), p99 = errors[errors.size() * 99 / 100];
  const double relRms = std::sqrt(sumRelSq / std::max(relCount, 1));
  std::printf("optical depth %d x %d x %d x %d: mean density error RMS %.4f, 99th percentile %.4f, max %.4f; relative RMS %.2f %%\n",
              size.x, size.y, size.z, size.w, rms, p99, errors.back(), 100.0 * relRms);
  EXPECT_LT(rms, kRmsTolerance);
  EXPECT_LT(p99, kP99Tolerance);
  EXPECT_LT(relRms, kRelativeRmsTolerance);
}

TEST(OpticalDepth, InterpolationHitsTexelsAndWrapsPeriodicAxes) {
  ParticleSettings s;
  s.volumeSize = 24;
  const glm::ivec4 size{4, 8, 4, 8};
  const OpticalDepthLut lut = computeOpticalDepth(makeDensityVolume(s), size, 32);
  for (int d = 0; d < size.w; ++d)
    for (int b = 0; b < size.y; ++b) {
      const glm::dvec4 unit((2 + 0.5) / size.x, (b + 0.5) / size.y, (1 + 0.5) / size.z, (d + 0.5) / size.w);
      EXPECT_NEAR(lut.interpolate(unit).x, lut.texels[lut.index(2, b, 1, d)].x, 1e-6);
    }
  // Between the last and the first azimuth texel (u = 0): the mean of the two.
  const glm::dvec4 seam(0.5 / size.x, 0.0, 0.5 / size.z, 0.5 / size.w);
  const double expected = 0.5 * (lut.texels[lut.index(0, 0, 0, 0)].x + lut.texels[lut.index(0, size.y - 1, 0, 0)].x);
  EXPECT_NEAR(lut.interpolate(seam).x, expected, 1e-6);
}

TEST(OpticalDepth, PackedLayoutHoldsEveryTexelOnce) {
  ParticleSettings s;
  s.volumeSize = 16;
  const glm::ivec4 size{4, 8, 4, 16};
  const OpticalDepthLut lut = computeOpticalDepth(makeDensityVolume(s), size, 16);
  const auto packed = lut.packedMeanDensityHalf();
  const glm::ivec3 ps = ref::odPackedSize(size);
  ASSERT_EQ(packed.size(), size_t(ps.x) * ps.y * ps.z);
  EXPECT_LE(ps.x, 256);
  EXPECT_LE(ps.z, 256);
  for (int d = 0; d < size.w; ++d)
    for (int c = 0; c < size.z; ++c)
      for (int b = 0; b < size.y; ++b)
        for (int a = 0; a < size.x; ++a) {
          const glm::ivec3 p = ref::odPackedTexel(glm::ivec4(a, b, c, d), size);
          const size_t o = (size_t(p.z) * ps.y + p.y) * ps.x + p.x;
          EXPECT_EQ(packed[o], glm::packHalf1x16(lut.texels[lut.index(a, b, c, d)].x));
        }
  // The packed lookup addresses the same texel centres: at a texel centre both fetches land on
  // the centres of their blocks' texels.
  const glm::dvec4 unit((1 + 0.5) / size.x, (3 + 0.5) / size.y, (2 + 0.5) / size.z, (5 + 0.5) / size.w);
  const ref::PackedLookup l = ref::odPackedLookup(unit, size);
  EXPECT_NEAR(l.weight, 0.0, 1e-12);
  const glm::ivec3 t = ref::odPackedTexel(glm::ivec4(1, 3, 2, 5), size);
  EXPECT_NEAR(l.uvw0.x * ps.x, t.x + 0.5, 1e-9);
  EXPECT_NEAR(l.uvw0.y * ps.y, t.y + 0.5, 1e-9);
  EXPECT_NEAR(l.uvw0.z * ps.z, t.z + 0.5, 1e-9);
}

// ------------------------------------------------------------------ scattering
TEST(Phase, HenyeyGreensteinAndCornetteShanksAreNormalised) {
  for (double g : {0.0, 0.5, 0.7, 0.9, 0.95})
    for (PhaseModel m : {PhaseModel::HenyeyGreenstein, PhaseModel::CornetteShanks}) {
      // Substitution nu = 1 - 2 u^2 crowds nodes at the forward peak.
      const int n = 400000;
      double sum = 0.0;
      for (int i = 0; i < n; ++i) {
        const double u = (i + 0.5) / n, nu = 1.0 - 2.0 * u * u;
        sum += phase(m, g, nu) * 4.0 * u / n;
      }
      EXPECT_NEAR(2.0 * kPi * sum, 1.0, 1e-5) << toString(m) << " g=" << g;
    }
}

// Settings small enough for tests: same algorithm, coarser discretisation.
ScatteringSettings testSettings() {
  ScatteringSettings s;
  s.lutSize = {16, 32, 16, 3};
  s.minOpticalRadius = 1.0;  // optical radii 1, 2, 4
  s.fieldRadius = 16;
  s.fieldZenith = 24;
  s.dirZenith = 20;
  s.dirAzimuth = 20;
  s.transportSteps = 20;
  return s;
}

const ScatteringLuts& testLuts() {
  static const ScatteringLuts luts = computeScattering(testSettings());
  return luts;
}

// The LUT texel geometry, as computeScattering defines it (start point in the x-z plane,
// tangent t1 in that plane towards increasing zenith, t2 = n x t1).
struct TexelRay {
  glm::dvec3 start, view;
};
TexelRay texelRay(glm::ivec4 n, int sz, int va, int vz) {
  const double zen = kPi * (sz + 0.5) / n.x, az = kPi * (va + 0.5) / n.y, vzen = 0.5 * kPi * (vz + 0.5) / n.z;
  const glm::dvec3 p(std::sin(zen), 0.0, std::cos(zen)), t1(std::cos(zen), 0.0, -std::sin(zen)), t2 = glm::cross(p, t1);
  return {p, -p * std::cos(vzen) + (t1 * std::cos(az) + t2 * std::sin(az)) * std::sin(vzen)};
}

double exitDist(const glm::dvec3& p, const glm::dvec3& d) {
  const double b = glm::dot(p, d), c = glm::dot(p, p) - 1.0;
  return std::max(0.0, -b + std::sqrt(std::max(b * b - c, 0.0)));
}

TEST(SingleScattering, MatchesAnIndependentQuadrature) {
  // integral_0^L sigma e^(-sigma t) e^(-sigma s(t)) dt by a 20000-point midpoint rule, s(t) the
  // distance to the surface towards the light (+Z): the production quadrature
  // (singleScatteringSteps quadratic segments, exact in e^(-sigma t)) is within 0.5 %.
  constexpr double kQuadratureTolerance = 5e-3;
  const glm::ivec4 n = testSettings().lutSize;
  for (int level = 0; level < n.w; ++level) {
    const double sigma = testSettings().minOpticalRadius * std::pow(2.0, level);
    for (auto [sz, va, vz] : {std::tuple{2, 5, 3}, std::tuple{8, 16, 10}, std::tuple{14, 30, 1}, std::tuple{10, 2, 15}}) {
      const TexelRay r = texelRay(n, sz, va, vz);
      const double L = exitDist(r.start, r.view);
      const int m = 20000;
      double sum = 0.0;
      for (int i = 0; i < m; ++i) {
        const double t = (i + 0.5) * L / m;
        const glm::dvec3 y = r.start + r.view * t;
        sum += sigma * std::exp(-sigma * t) * std::exp(-sigma * exitDist(y, {0, 0, 1})) * L / m;
      }
      const double lut = testLuts().single[testLuts().index(sz, va, vz, level)];
      EXPECT_NEAR(lut / sum, 1.0, kQuadratureTolerance) << "level " << level << " texel " << sz << "," << va << "," << vz;
    }
  }
}

TEST(MultipleScattering, EnergyIsConserved) {
  // Albedo 1: all light entering the sphere (pi, for irradiance 1 on a unit disk) leaves it,
  // unscattered, scattered once, or scattered more. Unscattered: closed form. Once: the exact
  // single-scattering integral with the sun's phase over the surface and the outgoing
  // directions (nodes crowded at the forward peak). More: the MS LUT by its own texel grid.
  const ScatteringSettings s = testSettings();
  const ScatteringLuts& luts = testLuts();
  const glm::ivec4 n = s.lutSize;
  // 1 % as the issue asks; the MS LUT's own midpoint quadrature contributes ~0.2 %.
  constexpr double kEnergyTolerance = 1e-2;
  for (int level = 0; level < n.w; ++level) {
    const double sigma = s.minOpticalRadius * std::pow(2.0, level);
    const double direct = 2.0 * kPi * (1.0 - std::exp(-2.0 * sigma) * (1.0 + 2.0 * sigma)) / (4.0 * sigma * sigma);
    // Once-scattered power: surface points by zenith (axial symmetry), outgoing directions in
    // a frame around the sunlight's direction of travel (-Z), theta = pi u^2.
    double once = 0.0;
    const int nz = 48, nt = 48, np = 48;
    for (int i = 0; i < nz; ++i) {
      const double zen = kPi * (i + 0.5) / nz;
      const glm::dvec3 x(std::sin(zen), 0.0, std::cos(zen));
      const double dA = 2.0 * kPi * std::sin(zen) * kPi / nz;
      for (int j = 0; j < nt; ++j) {
        const double u = (j + 0.5) / nt, th = kPi * u * u, dth = 2.0 * kPi * u / nt;
        for (int k = 0; k < np; ++k) {
          const double ph = 2.0 * kPi * (k + 0.5) / np;
          const glm::dvec3 w(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), -std::cos(th));
          const double cosOut = glm::dot(w, x);
          if (cosOut <= 0.0) continue;
          once += phase(s.phase, s.gSun, std::cos(th)) * singleScatteringNoPhase(sigma, x, w, 64) * cosOut *
                  std::sin(th) * dth * (2.0 * kPi / np) * dA;
        }
      }
    }
    double more = 0.0;
    for (int vz = 0; vz < n.z; ++vz)
      for (int va = 0; va < n.y; ++va)
        for (int sz = 0; sz < n.x; ++sz) {
          const double zen = kPi * (sz + 0.5) / n.x, vzen = 0.5 * kPi * (vz + 0.5) / n.z;
          const double dA = 2.0 * kPi * std::sin(zen) * kPi / n.x;
          const double dW = 2.0 * std::sin(vzen) * (0.5 * kPi / n.z) * (kPi / n.y);  // x2: mirror half
          more += luts.multiple[luts.index(sz, va, vz, level)] * std::cos(vzen) * dW * dA;
        }
    const double total = direct + once + more;
    std::printf("optical radius %.0f: unscattered %.4f + once %.4f + more %.4f = %.4f (pi = %.4f)\n", sigma, direct,
                once, more, total, kPi);
    EXPECT_NEAR(total / kPi, 1.0, kEnergyTolerance) << "optical radius " << sigma;
  }
}

// An independent estimate: a Monte Carlo path tracer of the homogeneous sphere, traced from
// the camera. Vertex k of a path is the sun's first scattering for the paths of order k
// (next-event estimation with the sun's phase, g = 0.9); paths continue by sampling the
// gather phase (g = 0.7); albedo 1 and exact sampling keep the weight 1.
struct McEstimate {
  double single = 0.0, multiple = 0.0, singleError = 0.0, multipleError = 0.0;  // error: one standard error
};

double sampleHgCos(double g, double u) {
  const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
  return (1.0 + g * g - s * s) / (2.0 * g);
}

McEstimate monteCarlo(double sigma, const TexelRay& ray, int paths, uint64_t seed) {
  Pcg32 rng(seed);
  const ScatteringSettings s = testSettings();
  const glm::dvec3 sunTravel(0, 0, -1);
  double s1 = 0, s1sq = 0, sm = 0, smsq = 0;
  for (int p = 0; p < paths; ++p) {
    glm::dvec3 pos = ray.start, dir = ray.view;  // backwards: against the light's travel
    double single = 0.0, multiple = 0.0;
    for (int k = 1; k < 100000; ++k) {
      const double t = -std::log(1.0 - rng.uniform()) / sigma;
      if (t >= exitDist(pos, dir)) break;
      pos += dir * t;
      // The light leaving this vertex travels along -dir; as the sun's first scattering:
      const double nee = phase(s.phase, s.gSun, glm::dot(sunTravel, -dir)) * std::exp(-sigma * exitDist(pos, {0, 0, 1}));
      (k == 1 ? single : multiple) += nee;
      // Continue: the light arriving here travelled along w_in with p(w_in . w_out), w_out = -dir.
      const double cosT = sampleHgCos(s.gGather, rng.uniform());
      const double phi = 2.0 * kPi * rng.uniform();
      const glm::dvec3 wOut = -dir;
      const glm::dvec3 a = std::abs(wOut.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
      const glm::dvec3 t1 = glm::normalize(glm::cross(wOut, a)), t2 = glm::cross(wOut, t1);
      const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
      const glm::dvec3 wIn = wOut * cosT + (t1 * std::cos(phi) + t2 * std::sin(phi)) * sinT;
      dir = -wIn;
    }
    s1 += single;
    s1sq += single * single;
    sm += multiple;
    smsq += multiple * multiple;
  }
  McEstimate e;
  e.single = s1 / paths;
  e.multiple = sm / paths;
  e.singleError = std::sqrt(std::max(0.0, s1sq / paths - e.single * e.single) / paths);
  e.multipleError = std::sqrt(std::max(0.0, smsq / paths - e.multiple * e.multiple) / paths);
  return e;
}

TEST(MultipleScattering, MatchesMonteCarloPathTracer) {
  // Per texel: |LUT - MC| within 3 standard errors of the MC mean plus the LUT's
  // discretisation error (field and direction grids, test settings), bounded at 8 %.
  constexpr double kDiscretisation = 0.08;
  constexpr double kSigmas = 3.0;
  const ScatteringLuts& luts = testLuts();
  const glm::ivec4 n = luts.size;
  int checked = 0;
  for (int level : {0, 2}) {
    const double sigma = testSettings().minOpticalRadius * std::pow(2.0, level);
    for (auto [sz, va, vz] : {std::tuple{2, 16, 4}, std::tuple{8, 5, 8}, std::tuple{13, 16, 4}, std::tuple{15, 28, 12}}) {
      const TexelRay r = texelRay(n, sz, va, vz);
      const McEstimate mc = monteCarlo(sigma, r, 40000, uint64_t(1000 * level + 10 * sz + vz));
      const double ms = luts.multiple[luts.index(sz, va, vz, level)];
      const double ssWithPhase =
          luts.single[luts.index(sz, va, vz, level)] * phase(PhaseModel::HenyeyGreenstein, 0.9, glm::dot(glm::dvec3(0, 0, -1), -r.view));
      std::printf("radius %.0f texel %2d,%2d,%2d: MS lut %.5f mc %.5f +- %.5f | SS lut %.5f mc %.5f +- %.5f\n", sigma, sz,
                  va, vz, ms, mc.multiple, mc.multipleError, ssWithPhase, mc.single, mc.singleError);
      EXPECT_NEAR(ms, mc.multiple, kSigmas * mc.multipleError + kDiscretisation * mc.multiple);
      EXPECT_NEAR(ssWithPhase, mc.single, kSigmas * mc.singleError + 0.01 * mc.single);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 8);
}

TEST(MultipleScattering, TailExtrapolationMatchesBruteForce) {
  // The saving: 18 orders and a geometric tail instead of every order until negligible. At a
  // coarse discretisation (the tail is a property of the order series, not of the grid), for
  // thick spheres where the series converges slowest (ratio ~0.9-0.95): worst texel error.
  ScatteringSettings s;
  s.lutSize = {8, 16, 8, 2};
  s.minOpticalRadius = 8.0;  // optical radii 8 and 16
  s.fieldRadius = 10;
  s.fieldZenith = 12;
  s.dirZenith = 12;
  s.dirAzimuth = 12;
  s.transportSteps = 16;
  ScatteringSettings brute = s, truncated = s;
  brute.maxOrders = 1000;  // stops by itself once an order carries < 1e-5 of the total
  brute.extrapolateTail = false;
  truncated.extrapolateTail = false;
  const ScatteringLuts a = computeScattering(s), b = computeScattering(brute), c = computeScattering(truncated);
  // Errors relative to the level's peak (the dark side of a thick sphere, where light arrives
  // only after hundreds of orders, is a few % of the peak and dominates any relative measure),
  // and of the level's total (the light the LUT carries).
  struct Err { double peakRelative = 0.0, total = 0.0; };
  auto error = [&](const ScatteringLuts& x) {
    Err e;
    const size_t per = b.multiple.size() / size_t(s.lutSize.w);
    for (int l = 0; l < s.lutSize.w; ++l) {
      double peak = 0.0, sx = 0.0, sb = 0.0;
      for (size_t i = l * per; i < (l + 1) * per; ++i) peak = std::max(peak, double(b.multiple[i]));
      for (size_t i = l * per; i < (l + 1) * per; ++i) {
        e.peakRelative = std::max(e.peakRelative, std::abs(x.multiple[i] - b.multiple[i]) / peak);
        sx += x.multiple[i];
        sb += b.multiple[i];
      }
      e.total = std::max(e.total, std::abs(sx / sb - 1.0));
    }
    return e;
  };
  const Err withTail = error(a), withoutTail = error(c);
  std::printf("optical radii 8, 16: 18 orders + tail vs %zu / %zu orders: worst %.3g of the peak, total %.3g; "
              "18 orders without tail: worst %.3g of the peak, total %.3g\n",
              b.report.levels[0].order_ms.size() + 1, b.report.levels[1].order_ms.size() + 1, withTail.peakRelative,
              withTail.total, withoutTail.peakRelative, withoutTail.total);
  // Measured here: with the tail 8 % of the peak at worst and 14 % of the total light for
  // optical radius 16 (the error is on the dark side, where light arrives after hundreds of
  // orders); without it 34 % and 45 %. The bounds are those figures plus a margin: a regression
  // guard, not a target (deeper orders for thick levels are an open item of issue #3).
  constexpr double kTailPeakTolerance = 0.10;
  constexpr double kTailTotalTolerance = 0.16;
  EXPECT_LT(withTail.peakRelative, kTailPeakTolerance);
  EXPECT_LT(withTail.total, kTailTotalTolerance);
  EXPECT_GT(withoutTail.total, 3.0 * withTail.total) << "the tail is what makes 18 orders enough";
}

// ------------------------------------------------------------------ cache
TEST(CloudLutCache, WarmLoadIsIdenticalAndCorruptionRecomputes) {
  const auto dir = std::filesystem::temp_directory_path() / ("cumulus-cloud-cache-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const BlobCache cache(dir);
  CloudLutSettings s;
  s.particle.volumeSize = 16;
  s.odSize = {4, 8, 4, 8};
  s.odSamples = 16;
  s.scattering = testSettings();
  s.scattering.lutSize = {8, 8, 4, 2};
  s.scattering.fieldRadius = 8;
  s.scattering.fieldZenith = 8;
  s.scattering.dirZenith = 8;
  s.scattering.dirAzimuth = 8;
  s.scattering.maxOrders = 4;
  CloudLutReport cold, warm, again;
  auto a = loadOrComputeCloudLuts(s, &cache, &cold);
  ASSERT_TRUE(a.ok());
  EXPECT_TRUE(cold.computed);
  auto b = loadOrComputeCloudLuts(s, &cache, &warm);
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(warm.loadedFromCache);
  EXPECT_EQ(serialize(*a), serialize(*b));
  EXPECT_EQ(a->scattering.multiple, b->scattering.multiple);
  const auto file = cache.pathFor("cloud-particle", cloudLutKey(s));
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x7f');
  }
  auto c = loadOrComputeCloudLuts(s, &cache, &again);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(again.computed);
  EXPECT_FALSE(again.cacheWarning.empty());
  EXPECT_EQ(serialize(*c), serialize(*a));
  // Every setting is in the key.
  CloudLutSettings t = s;
  t.particle.seed = 99;
  EXPECT_NE(cloudLutKey(t), cloudLutKey(s));
  t = s;
  t.scattering.gGather = 0.71;
  EXPECT_NE(cloudLutKey(t), cloudLutKey(s));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cumulus::lut

namespace cumulus::lut {
namespace {

TEST(OpticalDepth, RotationAboutTheVerticalIsAnAzimuthOffset) {
  // The LUT of the particle turned by alpha about +Y equals the reference LUT looked up with
  // odRotateUnit(., alpha). alpha = 3 start-azimuth texels, so both sides sit on texel centres;
  // the rotated particle is sampled from the analytic density (a new volume), so trilinear
  // resampling of the 48^3 volume bounds the difference.
  ParticleSettings s;
  s.volumeSize = 48;
  const glm::ivec4 size{8, 16, 8, 16};
  const double alpha = 3.0 * 2.0 * kPi / size.y;
  const DensityVolume ref0 = makeDensityVolume(s);
  DensityVolume turned = ref0;
  for (int z = 0; z < s.volumeSize; ++z)
    for (int y = 0; y < s.volumeSize; ++y)
      for (int x = 0; x < s.volumeSize; ++x) {
        const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / double(s.volumeSize) * 2.0 - 1.0;
        // Density of the turned particle at p = reference density at p turned back. Turning
        // by +alpha increases atan(z, x) by alpha.
        const double c = std::cos(-alpha), sn = std::sin(-alpha);
        const glm::dvec3 q(c * p.x - sn * p.z, p.y, sn * p.x + c * p.z);
        turned.values[(size_t(z) * s.volumeSize + y) * s.volumeSize + x] = float(particleDensity(s, q));
      }
  const OpticalDepthLut a = computeOpticalDepth(ref0, size, 48), b = computeOpticalDepth(turned, size, 48);
  constexpr double kResampleTolerance = 0.03;
  double worst = 0.0;
  for (int d = 0; d < size.w; ++d)
    for (int c = 0; c < size.z; ++c)
      for (int bb = 0; bb < size.y; ++bb)
        for (int aa = 0; aa < size.x; ++aa) {
          const glm::dvec4 unit((aa + 0.5) / size.x, (bb + 0.5) / size.y, (c + 0.5) / size.z, (d + 0.5) / size.w);
          const double viaOffset = a.interpolate(ref::odRotateUnit(unit, alpha)).x;
          worst = std::max(worst, std::abs(viaOffset - b.texels[b.index(aa, bb, c, d)].x));
        }
  EXPECT_LT(worst, kResampleTolerance);
  // And the offset is not a no-op: without it the tables differ by much more.
  double unrotated = 0.0;
  for (size_t i = 0; i < a.texels.size(); ++i) unrotated = std::max(unrotated, double(std::abs(a.texels[i].x - b.texels[i].x)));
  EXPECT_GT(unrotated, 3.0 * worst);
}

}  // namespace
}  // namespace cumulus::lut
