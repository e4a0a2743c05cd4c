// Analytic truths of the atmosphere math, on the double-precision build of the very functions
// the shaders run (shaders/lib/atmosphere.glsl).
#include <gtest/gtest.h>

#include "atmosphere/reference_lib.hpp"
#include "common/geometry.hpp"

namespace cumulus::atmosphere {
namespace {

using namespace ref;

// Quadrature over the sphere of a phase function p(nu): 2 pi * integral of p over nu in [-1, 1].
template <class F>
double sphereIntegral(F p, int n = 200000) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double nu = -1.0 + (i + 0.5) * 2.0 / n;
    sum += p(nu);
  }
  return 2.0 * ATMO_PI * sum * 2.0 / n;
}

// Midpoint quadrature with 2e5 points of a smooth integrand: error well below 1e-6.
constexpr double kPhaseNormTolerance = 1e-6;
// For g = 0.99 the forward peak is narrow (width ~ 1 - g); the same quadrature is then good to ~1e-4.
constexpr double kPhaseNormTolerancePeaked = 2e-4;

TEST(Phase, RayleighIsNormalised) { EXPECT_NEAR(sphereIntegral(rayleighPhase), 1.0, kPhaseNormTolerance); }

TEST(Phase, IsotropicIsNormalised) {
  EXPECT_NEAR(sphereIntegral([](double) { return isotropicPhase(); }), 1.0, kPhaseNormTolerance);
}

TEST(Phase, CornetteShanksIsNormalisedForEveryG) {
  for (double g : {0.0, 0.3, 0.76, 0.8, 0.9})
    EXPECT_NEAR(sphereIntegral([g](double nu) { return cornetteShanksPhase(g, nu); }), 1.0, kPhaseNormTolerance) << g;
  EXPECT_NEAR(sphereIntegral([](double nu) { return cornetteShanksPhase(0.99, nu); }, 2000000), 1.0,
              kPhaseNormTolerancePeaked);
}

TEST(Phase, CornetteShanksWithZeroGIsRayleighShaped) {
  for (double nu : {-1.0, -0.3, 0.0, 0.5, 1.0}) EXPECT_NEAR(cornetteShanksPhase(0.0, nu), rayleighPhase(nu), 1e-12);
}

AtmosphereParams earth() { return widen(toGpu(AtmosphereSettings{})); }

// A uniform medium: scale heights far larger than the atmosphere make the density 1 everywhere
// (to 1e-8), and no ozone.
AtmosphereParams uniformMedium() {
  AtmosphereSettings s;
  s.rayleighScaleHeight_m = 1e13;
  s.mieScaleHeight_m = 1e13;
  s.ozoneDensityScale = 0.0;
  return widen(toGpu(s));
}

TEST(Transmittance, UniformMediumIsBeerLambert) {
  const AtmosphereParams atm = uniformMedium();
  const Vec3 sigma = atm.rayleighScattering_per_m + atm.mieExtinction_per_m;
  for (double h : {10.0, 1000.0, 20000.0})
    for (double mu : {1.0, 0.5, 0.1, -0.05}) {
      const double r = atm.bottomRadius_m + h;
      const double d = distanceToTopBoundary(atm, r, mu);
      const Vec3 t = computeTransmittanceToTop(atm, r, mu, ATMO_TRANSMITTANCE_STEPS);
      // The density differs from 1 by at most h / H ~ 1e-8, so the optical depth is sigma d to ~1e-8.
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(-std::log(t[c]) / (sigma[c] * d), 1.0, 1e-7) << h << " " << mu;
    }
}

TEST(Transmittance, ExponentialProfileVerticalMatchesClosedForm) {
  // Straight up from the ground through an exponential layer: optical depth sigma H (1 - e^(-top/H)),
  // exact for a flat slab; the curvature changes nothing along the vertical.
  AtmosphereSettings s;
  s.mieDensityScale = 0.0;
  s.ozoneDensityScale = 0.0;
  const AtmosphereParams atm = widen(toGpu(s));
  const double H = atm.rayleighScaleHeight_m, top = atm.topRadius_m - atm.bottomRadius_m;
  const Vec3 t = computeTransmittanceToTop(atm, atm.bottomRadius_m, 1.0, 4000);
  for (int c = 0; c < 3; ++c) {
    const double expected = std::exp(-atm.rayleighScattering_per_m[c] * H * (1.0 - std::exp(-top / H)));
    EXPECT_NEAR(t[c], expected, 1e-7);
  }
}

TEST(Transmittance, ParameterisationRoundTrips) {
  const AtmosphereParams atm = earth();
  const IVec2 size(ATMO_TRANSMITTANCE_W, ATMO_TRANSMITTANCE_H);
  for (double h : {0.0, 5.0, 1000.0, 30000.0, 99000.0})
    for (double mu : {1.0, 0.7, 0.2, 0.0}) {
      const double r = atm.bottomRadius_m + h;
      // Only rays above the horizon are in the table.
      const double rho = std::sqrt(r * r - atm.bottomRadius_m * atm.bottomRadius_m);
      if (mu < -rho / r) continue;
      const Vec2 uv = transmittanceUvFromRMu(atm, r, mu, size);
      const Vec2 back = rMuFromTransmittanceUv(atm, uv, size);
      EXPECT_NEAR(back.x, r, 1e-3 * std::max(1.0, h)) << h << " " << mu;
      EXPECT_NEAR(back.y, mu, 1e-6) << h << " " << mu;
    }
}

TEST(Transmittance, StepCountIsConverged) {
  // ATMO_TRANSMITTANCE_STEPS is claimed converged to 0.1 % in optical depth (the quantity that
  // is integrated; near the horizon T itself is ~1e-4 and its relative error is tau times larger):
  // compare with 16x the steps.
  const AtmosphereParams atm = earth();
  for (double mu : {1.0, 0.3, 0.05, 0.0}) {
    const double r = atm.bottomRadius_m + 10.0;
    const Vec3 a = computeTransmittanceToTop(atm, r, mu, ATMO_TRANSMITTANCE_STEPS);
    const Vec3 b = computeTransmittanceToTop(atm, r, mu, 16 * ATMO_TRANSMITTANCE_STEPS);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(std::log(a[c]) / std::log(b[c]), 1.0, 1e-3) << mu << " channel " << c;
  }
}

TEST(Geometry, HorizonAndGroundIntersection) {
  const AtmosphereParams atm = earth();
  const double h = 2.0, r = atm.bottomRadius_m + h;
  const double muHorizon = -std::sqrt(h * (2.0 * atm.bottomRadius_m + h)) / r;
  EXPECT_TRUE(rayIntersectsGround(atm, r, muHorizon - 1e-6));
  EXPECT_FALSE(rayIntersectsGround(atm, r, muHorizon + 1e-6));
  // Straight down the ground is h away; the horizon is sqrt(2 R h) away (~5 km at 2 m).
  EXPECT_NEAR(distanceToBottomBoundary(atm, r, -1.0), h, 1e-6);
  EXPECT_NEAR(distanceToBottomBoundary(atm, r, muHorizon), std::sqrt(h * (2.0 * atm.bottomRadius_m + h)), 1.0);
  EXPECT_NEAR(distanceToTopBoundary(atm, atm.bottomRadius_m, 1.0), atm.topRadius_m - atm.bottomRadius_m, 1e-6);
}

TEST(SkyView, ZenithMappingRoundTripsAndSplitsAtTheHorizon) {
  const AtmosphereParams atm = earth();
  for (double h : {2.0, 1500.0, 12000.0}) {
    const double r = atm.bottomRadius_m + h;
    const double thetaH = horizonZenithAngle(atm, r);
    EXPECT_GT(thetaH, ATMO_PI / 2);
    EXPECT_NEAR(skyViewZenithFromUnit(atm, r, 0.5), thetaH, 1e-12);
    EXPECT_NEAR(skyViewZenithFromUnit(atm, r, 1.0), 0.0, 1e-12);
    EXPECT_NEAR(skyViewZenithFromUnit(atm, r, 0.0), ATMO_PI, 1e-12);
    for (double v : {0.02, 0.3, 0.49, 0.51, 0.8, 0.99}) {
      const double theta = skyViewZenithFromUnit(atm, r, v);
      EXPECT_NEAR(skyViewUnitFromZenith(atm, r, theta, v < 0.5), v, 1e-9);
    }
  }
}

TEST(SkyView, GroundInTheTableMatchesDirectEvaluation) {
  // The sky-view table's rows below the horizon hold the air's in-scatter plus the lit ground
  // seen through it. Looked up between texels (reference table sizes), that must agree with
  // evaluating the same ray directly: in-scatter and transmittance integrated with 4x the steps
  // and the ground's radiance at the exact hit point.
  const gpu::AtmosphereParams g = toGpu(AtmosphereSettings{});
  const AtmosphereParams atm = widen(g);
  const LutSizes sizes;
  const PrecomputedTables t = computePrecomputed(g, sizes);
  Table skyView(int(sizes.skyView.width), int(sizes.skyView.height));
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  b.irradiance = &t.irradiance;
  b.skyView = &skyView;
  TableScope scope(b);
  // Bilinear interpolation on the reference table (192 x 108; the rows crowd towards the
  // horizon), where the ground's distance and so the air's share change fastest: measured
  // 0.8 % worst (0.2 degrees below the horizon) and 0.014 % on average; bounds at about twice
  // the worst and seven times the mean, far below what a missing or misplaced ground term gives.
  constexpr double kGroundWorstTolerance = 1.5e-2;
  constexpr double kGroundMeanTolerance = 1e-3;
  double worst = 0.0, sum = 0.0;
  int count = 0;
  for (double altitude : {2.0, 1500.0, 9000.0})
    for (double elevation : {63.0, 21.0, 4.0}) {
      const double r = atm.bottomRadius_m + altitude;
      const double muSun = std::sin(elevation * ATMO_PI / 180.0);
      for (int y = 0; y < skyView.height; ++y)
        for (int x = 0; x < skyView.width; ++x) skyView.at(x, y) = skyViewTexel(atm, r, muSun, IVec2(x, y), size2(&skyView));
      const Vec3 sunDir = sunDirectionInTablePlane(muSun);
      const double thetaH = horizonZenithAngle(atm, r);
      // Directions between texel centres, from straight down to 0.2 degrees below the horizon.
      for (int i = 0; i < 23; ++i)
        for (int j = 0; j < 7; ++j) {
          const double s = (i + 0.37) / 23.0;
          const double theta = thetaH + 0.0035 + (ATMO_PI - thetaH - 0.0035) * s * s;
          const double azimuth = ATMO_PI * (j + 0.41) / 7.0;
          const double mu = std::cos(theta);
          ASSERT_TRUE(rayIntersectsGround(atm, r, mu));
          const Vec3 dir(std::sin(theta) * std::cos(azimuth), mu, std::sin(theta) * std::sin(azimuth));
          const Vec3 pos(0.0, r, 0.0);
          const double d = distanceToBottomBoundary(atm, r, mu);
          const ScatteringResult air = integrateScattering(atm, pos, dir, sunDir, 0.0, d, 4 * ATMO_SKYVIEW_STEPS, true);
          const Vec3 direct = air.radiance + air.transmittance * groundRadiance(atm, normalize(pos + dir * d), sunDir);
          const Vec3 table = skyViewLookup(atm, r, mu, azimuth, true);
          for (int c = 0; c < 3; ++c) {
            const double e = std::abs(table[c] / direct[c] - 1.0);
            worst = std::max(worst, e);
            sum += e;
            ++count;
          }
        }
    }
  EXPECT_LT(worst, kGroundWorstTolerance);
  EXPECT_LT(sum / count, kGroundMeanTolerance);
  std::printf("ground through the sky-view table: worst %.3g %%, mean %.3g %% off direct evaluation\n", 100.0 * worst,
              100.0 * sum / count);
}

TEST(SunDisk, DeliversTheSolarIrradiance) {
  // Integrating the disk's radiance over its solid angle gives back the solar irradiance.
  const AtmosphereParams atm = earth();
  const double alpha = atm.sunAngularRadius_rad;
  const int n = 20000;
  Vec3 sum(0.0);
  for (int i = 0; i < n; ++i) {
    const double theta = (i + 0.5) * alpha / n;
    sum += sunDiskRadiance(atm, std::cos(theta)) * (2.0 * ATMO_PI * std::sin(theta) * alpha / n);
  }
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c] / atm.solarIrradiance[c], 1.0, 1e-4);
  EXPECT_EQ(sunDiskRadiance(atm, std::cos(1.01 * alpha)).x, 0.0);
  // Limb darkening: the centre is brighter than the edge.
  EXPECT_GT(sunDiskRadiance(atm, 1.0).y, sunDiskRadiance(atm, std::cos(0.99 * alpha)).y);
}

TEST(SingleScattering, OpticallyThinZenithMatchesClosedForm) {
  // Rayleigh only, density x 1e-4 (optical depth ~1e-5): transmittance ~ 1 and multiple
  // scattering ~ tau^2 vanish, so zenith radiance with the sun at zenith is
  // E * sigma * H (1 - e^(-top/H)) * P_R(1). The quadratic sky-view stepping is exact to ~1e-3 here.
  AtmosphereSettings s;
  s.rayleighDensityScale = 1e-4;
  s.mieDensityScale = 0.0;
  s.ozoneDensityScale = 0.0;
  s.groundAlbedo = 0.0;  // light reflected by the ground and scattered once would add ~40 %
  const gpu::AtmosphereParams g = toGpu(s);
  const AtmosphereParams atm = widen(g);
  LutSizes sizes;
  sizes.transmittance = {64, 16, 1};
  sizes.multiscatter = {8, 8, 1};
  sizes.irradiance = {8, 4, 1};
  const PrecomputedTables t = computePrecomputed(g, sizes);
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  TableScope scope(b);
  const double r = atm.bottomRadius_m + 1.0;
  const Vec3 up(0.0, 1.0, 0.0);
  const ScatteringResult res =
      integrateScattering(atm, Vec3(0.0, r, 0.0), up, up, 0.0, distanceToTopBoundary(atm, r, 1.0), ATMO_SKYVIEW_STEPS, true);
  const double H = atm.rayleighScaleHeight_m, top = atm.topRadius_m - r;
  for (int c = 0; c < 3; ++c) {
    const double expected =
        atm.solarIrradiance[c] * atm.rayleighScattering_per_m[c] * H * (1.0 - std::exp(-top / H)) * rayleighPhase(1.0);
    EXPECT_NEAR(res.radiance[c] / expected, 1.0, 2e-3) << c;
  }
}

TEST(InScattering, StepCountIsConverged) {
  const gpu::AtmosphereParams g = toGpu(AtmosphereSettings{});
  const AtmosphereParams atm = widen(g);
  LutSizes sizes;
  sizes.transmittance = {128, 32, 1};
  sizes.multiscatter = {16, 16, 1};
  sizes.irradiance = {8, 4, 1};
  const PrecomputedTables t = computePrecomputed(g, sizes);
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  TableScope scope(b);
  const double r = atm.bottomRadius_m + 2.0;
  const Vec3 sun = normalize(Vec3(0.8, 0.3, 0.1));
  double worst = 0.0;
  for (double mu : {1.0, 0.5, 0.1, 0.02, 0.0, -0.2})
    for (double az : {0.0, 1.5, 3.0}) {
      const double s2 = std::sqrt(1.0 - mu * mu);
      const Vec3 dir(s2 * std::cos(az), mu, s2 * std::sin(az));
      const double tMax = distanceToBoundary(atm, r, mu);
      const Vec3 a = integrateScattering(atm, Vec3(0.0, r, 0.0), dir, sun, 0.0, tMax, ATMO_SKYVIEW_STEPS, true).radiance;
      const Vec3 ref4 = integrateScattering(atm, Vec3(0.0, r, 0.0), dir, sun, 0.0, tMax, 4 * ATMO_SKYVIEW_STEPS, true).radiance;
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(a[c] / ref4[c] - 1.0));
    }
  // 0.5 %: below what 8-bit output can show after the tone curve (one code is ~0.8 % at mid-grey).
  constexpr double kInScatterStepTolerance = 5e-3;
  EXPECT_LT(worst, kInScatterStepTolerance);
  std::printf("in-scattering: %d vs %d steps differ by at most %.3g %%\n", ATMO_SKYVIEW_STEPS, 4 * ATMO_SKYVIEW_STEPS,
              100.0 * worst);
}

TEST(MultipleScattering, AddsLightAndGrowsWithDensity) {
  // Psi_ms is positive, and more air scatters more light back (optically thin regime).
  LutSizes sizes;
  sizes.transmittance = {64, 16, 1};
  sizes.multiscatter = {8, 8, 1};
  sizes.irradiance = {8, 4, 1};
  AtmosphereSettings thin;
  thin.rayleighDensityScale = 0.5;
  const auto a = computePrecomputed(toGpu(AtmosphereSettings{}), sizes);
  const auto b = computePrecomputed(toGpu(thin), sizes);
  const glm::dvec3 ms = a.multiscatter.at(7, 0);  // sun at zenith, ground level
  const glm::dvec3 msThin = b.multiscatter.at(7, 0);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(ms[c], 0.0);
    EXPECT_GT(ms[c], msThin[c]);
  }
  // Sun deep below the horizon at the ground: no light at all.
  EXPECT_LT(a.multiscatter.at(0, 0).y, 1e-3 * ms.y);
}

TEST(SkyIrradiance, PositiveBelowSunAndBoundedByTheSun) {
  LutSizes sizes;
  sizes.transmittance = {64, 16, 1};
  sizes.multiscatter = {8, 8, 1};
  sizes.irradiance = {16, 4, 1};
  const auto params = toGpu(AtmosphereSettings{});
  const auto t = computePrecomputed(params, sizes);
  const glm::dvec3 noon = t.irradiance.at(15, 0);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(noon[c], 0.0);
    // The sky cannot deliver more than the sun it scatters.
    EXPECT_LT(noon[c], params.solarIrradiance[c]);
  }
  // Blue sky: more blue than red skylight.
  EXPECT_GT(noon.z, noon.x);
}

TEST(LightAtPoint, TableLookupsMatchDirectIntegration) {
  // What the clouds will be lit by, at points between texel centres: the table lookups agree
  // with integrating directly at that exact point, to the tables' interpolation error.
  const gpu::AtmosphereParams g = toGpu(AtmosphereSettings{});
  const AtmosphereParams atm = widen(g);
  const LutSizes sizes;  // reference sizes: this is the accuracy the renderer gets
  const PrecomputedTables t = computePrecomputed(g, sizes);
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  b.irradiance = &t.irradiance;
  TableScope scope(b);
  // Bilinear interpolation of the tables at reference size plus the quadrature error of the
  // irradiance table's 24 x 24 nodes (~0.5 %, see skyIrradianceDirect): within 1.5 %.
  constexpr double kInterpolationTolerance = 1.5e-2;
  for (double altitude : {1500.0, 4321.0})
    for (double elevation : {63.0, 21.0, 4.0}) {
      const Vec3 sun = Vec3(directionFromAzimuthElevation(30.0, elevation));
      const Vec3 world(0.0, altitude, 0.0);
      const PointLight light = lightAtPoint(atm, world, sun);
      const double r = atm.bottomRadius_m + altitude, muSun = sun.y;
      const Vec3 directT = computeTransmittanceToTop(atm, r, muSun, 4 * ATMO_TRANSMITTANCE_STEPS);
      // The same integral at exactly this point, with twice the nodes per axis.
      const Vec3 direct = skyIrradianceDirect(atm, r, muSun, 2 * ATMO_IRRADIANCE_DIRS);
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(light.sunTransmittance[c] / directT[c], 1.0, kInterpolationTolerance) << altitude << " " << elevation;
        EXPECT_NEAR(light.skyIrradiance[c] / direct[c], 1.0, kInterpolationTolerance) << altitude << " " << elevation;
      }
    }
}

TEST(Camera, BasisFollowsTheConventions) {
  const CameraBasis north = cameraBasis(0.0, 0.0, 0.0);
  EXPECT_NEAR(north.forward.z, -1.0, 1e-12);
  EXPECT_NEAR(north.right.x, 1.0, 1e-12);
  EXPECT_NEAR(north.up.y, 1.0, 1e-12);
  const CameraBasis east = cameraBasis(90.0, 0.0, 0.0);
  EXPECT_NEAR(east.forward.x, 1.0, 1e-12);
  EXPECT_NEAR(east.right.z, 1.0, 1e-12);  // facing east, south (+Z) is to the right
  const CameraBasis b = cameraBasis(37.0, 12.0, 25.0);
  EXPECT_NEAR(glm::length(b.forward), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(b.forward, b.right), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(b.forward, b.up), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(glm::cross(b.right, b.up), -b.forward), 1.0, 1e-12);  // right-handed, looking down -forward... 
  // Positive roll banks right: the camera's right vector points below the horizon.
  EXPECT_LT(b.right.y, 0.0);
  const glm::dvec3 sun = directionFromAzimuthElevation(90.0, 30.0);
  EXPECT_NEAR(sun.x, std::cos(radians(30.0)), 1e-12);
  EXPECT_NEAR(sun.y, 0.5, 1e-12);
}

}  // namespace
}  // namespace cumulus::atmosphere
