// The cloud field on the CPU: coverage, rings, particles, order.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <map>
#include <tuple>

#include "clouds/diffusion_lib.hpp"
#include "clouds/field.hpp"
#include "clouds/silhouette_lib.hpp"
#include "clouds/shadow.hpp"
#include "clouds/sun_depth_lib.hpp"
#include "clouds/tiles.hpp"
#include "lut/noise.hpp"
#include "lut/particle_lib.hpp"

#include <glm/gtc/matrix_transform.hpp>

namespace cumulus::clouds {
namespace {

CloudSettings settings(double coverage) {
  CloudSettings s;
  s.coverage = coverage;
  return s;
}

TEST(Coverage, MoreCoverageCoversMore) {
  double previous = -1.0;
  for (double c : {0.0, 0.2, 0.5, 0.9}) {
    const CloudSettings s = settings(c);
    double covered = 0.0;
    for (int i = 0; i < 400; ++i) covered += coverageAt(s, {i * 173.0, i * 311.0 - 20000.0});
    EXPECT_GT(covered, previous) << c;
    previous = covered;
  }
  const CloudSettings none = settings(0.0);
  for (int i = 0; i < 100; ++i) EXPECT_LT(coverageAt(none, {i * 500.0, 0.0}), 0.02) << "coverage 0 clears the sky";
}

TEST(Coverage, TheWindMovesTheField) {
  CloudSettings s = settings(0.5);
  s.wind_mps = {10.0, -4.0};  // east 10, south 4
  CloudSettings later = s;
  later.time_s = 120.0;
  for (int i = 0; i < 50; ++i) {
    const glm::dvec2 p(i * 211.0, i * 97.0);
    // After t the field that was at p is at p + (east, -north) * t (x east, z south).
    EXPECT_NEAR(coverageAt(later, p + glm::dvec2(10.0, 4.0) * 120.0), coverageAt(s, p), 1e-9);
  }
}

TEST(Particles, DeterministicAndSortedBackToFront) {
  const CloudSettings s = settings(0.6);
  const glm::dvec3 cam(120.0, 2.0, -40.0);
  const auto a = buildParticles(s, cam), b = buildParticles(s, cam);
  ASSERT_GT(a.size(), 100u);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])), 0) << "same request, same particles";
  for (size_t i = 1; i < a.size(); ++i)
    EXPECT_GE(glm::length(glm::vec3(a[i - 1].centre_m)), glm::length(glm::vec3(a[i].centre_m)) - 1e-3f);
  CloudSettings other = s;
  other.seed = 2;
  const auto c = buildParticles(other, cam);
  EXPECT_FALSE(c.size() == a.size() && std::memcmp(c.data(), a.data(), a.size() * sizeof(a[0])) == 0)
      << "another seed, other clouds";
}

TEST(Particles, FlatBasesAtTheBaseAltitude) {
  const CloudSettings s = settings(0.7);
  const glm::dvec3 cam(0.0, 2.0, 0.0);
  for (const auto& p : buildParticles(s, cam)) {
    if (p.extra.y < -0.99f) continue;  // upper layers are not cut
    // The cut plane (unit-sphere y = extra.y along the local vertical) lies at the base altitude.
    const glm::dvec3 world = glm::dvec3(glm::vec3(p.centre_m)) + cam;
    const glm::dvec3 up(glm::vec3(p.axisY));
    const glm::dvec3 cut = world + up * double(p.extra.y * p.axisY.w);
    const double altitude = glm::length(cut - glm::dvec3(0.0, -s.planetRadius_m, 0.0)) - s.planetRadius_m;
    EXPECT_NEAR(altitude, s.baseAltitude_m, 0.5);
  }
}

// Moving the camera a little changes every particle's weight a little: no particle appears or
// vanishes with a large weight, at ring boundaries as anywhere (a camera path across one).
TEST(Particles, NoPoppingAlongACameraPathAcrossRingBoundaries) {
  const CloudSettings s = settings(0.6);
  auto weights = [&](glm::dvec3 cam) {
    std::map<std::tuple<int, int, int, float>, float> w;  // keyed by rounded world position and size
    for (const auto& p : buildParticles(s, cam)) {
      const glm::dvec3 world = glm::dvec3(glm::vec3(p.centre_m)) + cam;
      w[{int(std::lround(world.x)), int(std::lround(world.y)), int(std::lround(world.z)), p.axisX.w}] = p.centre_m.w;
    }
    return w;
  };
  // Ring 0 is 16 x 300 m: its edges, where it hands over to ring 1, are ~2.4 km out; walking
  // 3 km in 25 m steps sweeps every particle of the inner rings across a boundary.
  const double sigmaMax = kSigmaBase_per_m * s.density;
  const double kMaxStepChange = 0.08;  // of the full extinction per 25 m step (band: 600 m)
  auto prev = weights({0.0, 2.0, 0.0});
  for (int step = 1; step <= 120; ++step) {
    const auto cur = weights({25.0 * step, 2.0, 10.0 * step});
    for (const auto& [key, w] : cur) {
      auto it = prev.find(key);
      const float before = it == prev.end() ? 0.0f : it->second;
      ASSERT_LT(std::abs(w - before), kMaxStepChange * sigmaMax) << "step " << step;
    }
    for (const auto& [key, w] : prev) {
      if (!cur.count(key)) {
        ASSERT_LT(w, kMaxStepChange * sigmaMax) << "step " << step << ": a particle vanished";
      }
    }
    prev = cur;
  }
}

// The wind moves the coverage field over the fixed world cells: a particle must fade in and out
// with it (no particle appears or vanishes with a large extinction), and the light-occlusion
// walk's depths must follow smoothly (its neighbour smoothing has no hard limits, and its tile
// grid, which follows the particles' extent, must not show). 0.5 s steps of 10 m/s wind over
// 100 s: 1 km of drift, so a few hundred particles cross their thresholds.
TEST(Particles, NoPoppingAsTheWindMovesTheField) {
  CloudSettings s = settings(0.5);
  s.wind_mps = {10.0, 0.0};
  const glm::dvec3 cam(0.0, 2.0, 0.0), toSun = glm::normalize(glm::dvec3(0.3, 0.8, -0.2));
  struct State {
    float sigma, toward, away;
  };
  auto field = [&](double t) {
    CloudSettings at = s;
    at.time_s = t;
    auto ps = buildParticles(at, cam);
    computeLightOcclusion(ps, toSun, at.quality.innerCellSize_m);
    std::map<std::pair<long, long>, State> m;  // keyed by world x, z: fixed per cell and layer
    for (const auto& p : ps) m[{std::lround(p.centre_m.x * 10.0f), std::lround(p.centre_m.z * 10.0f)}] = {p.centre_m.w, p.extra.z, p.extra.w};
    return m;
  };
  const double sigmaMax = kSigmaBase_per_m * s.density;
  // A particle's extinction changes by at most kMaxFadeStep of the full one per 5 m step:
  // measured 0.154 where the field's edge (about 100 m wide) sweeps over a cell; without the
  // fade-in a particle appears with 0.4 of it at least (measured 0.589).
  const double kMaxFadeStep = 0.25;
  // Optical depth towards or away from the sun, per step, times the particle's share of the full
  // extinction: measured 2.87 with the tapers, 9.26 with hard limits on the smoothing and 6.65
  // without the fade-in.
  const double kMaxDepthStep = 4.5;
  auto prev = field(0.0);
  double worstSigma = 0.0, worstDepth = 0.0;
  int appeared = 0;
  for (int step = 1; step <= 200; ++step) {
    const auto cur = field(0.5 * step);
    for (const auto& [key, c] : cur) {
      auto it = prev.find(key);
      const State before = it == prev.end() ? State{0.0f, c.toward, c.away} : it->second;
      appeared += it == prev.end();
      worstSigma = std::max(worstSigma, std::abs(double(c.sigma - before.sigma)) / sigmaMax);
      // Weighted by how much the particle shows (a fading particle takes its neighbours' depth).
      const double shows = std::min(c.sigma, before.sigma) / sigmaMax;
      worstDepth = std::max({worstDepth, shows * std::abs(double(c.toward - before.toward)), shows * std::abs(double(c.away - before.away))});
    }
    for (const auto& [key, p] : prev)
      if (!cur.count(key)) worstSigma = std::max(worstSigma, double(p.sigma) / sigmaMax);
    prev = cur;
  }
  std::printf("over 200 steps: %d particles appeared; worst change per step: extinction %.4f of full, depth %.3f\n", appeared,
              worstSigma, worstDepth);
  EXPECT_GT(appeared, 50);
  EXPECT_LT(worstSigma, kMaxFadeStep);
  EXPECT_LT(worstDepth, kMaxDepthStep);
}

TEST(Quality, PresetsAndErrors) {
  EXPECT_TRUE(qualityPreset("draft").ok());
  EXPECT_TRUE(qualityPreset("normal").ok());
  EXPECT_TRUE(qualityPreset("high").ok());
  EXPECT_FALSE(qualityPreset("ultra").ok());
  const auto d = qualityPreset("draft"), h = qualityPreset("high");
  EXPECT_LT(d->rings * d->cellsPerSide * d->layersPerCell, h->rings * h->cellsPerSide * h->layersPerCell);
}

}  // namespace
}  // namespace cumulus::clouds

namespace cumulus::clouds {
namespace {

lut::gpu::CloudParticle sphereAt(glm::vec3 c, float r, float sigma) {
  lut::gpu::CloudParticle p{};
  p.centre_m = glm::vec4(c, sigma);
  p.axisX = glm::vec4(1, 0, 0, r);
  p.axisY = glm::vec4(0, 1, 0, r);
  p.axisZ = glm::vec4(0, 0, 1, r);
  p.extra = glm::vec4(0, -1, 0, 0);
  return p;
}

// ---- light diffusing between particles (shaders/lib/diffusion.glsl)

// The cosine of a Henyey-Greenstein deflection of asymmetry g from a uniform number x in [0, 1)
// (the inverse of its cumulative distribution; uniform for g = 0).
double henyeyGreensteinCosine(double g, double x) {
  if (std::abs(g) <= 1e-6) return 2.0 * x - 1.0;
  const double k = (1.0 - g * g) / (1.0 - g + 2.0 * g * x);
  return (1.0 + g * g - k * k) / (2.0 * g);
}

// A conservative slab of optical depth tau lit by a beam at normal incidence, scattering with a
// Henyey-Greenstein phase function of asymmetry g: the fractions of the beam's photons that leave
// through the lit side (R) and through the other (T), by Monte Carlo.
// With `diffuse`, the light arrives from the whole hemisphere instead (cosine-weighted, as from
// a uniform sky); `mu0` is the beam's direction cosine into the slab otherwise (tau is then the
// slab's depth along its normal).
std::pair<double, double> monteCarloSlab(double tau, double g, int photons, uint64_t seed, bool diffuse = false,
                                         double mu0 = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int reflected = 0, transmitted = 0;
  for (int n = 0; n < photons; ++n) {
    // Optical depth below the lit side; direction cosine into the slab.
    double z = 0.0, mu = diffuse ? std::sqrt(1.0 - u01(rng)) : mu0;
    for (;;) {
      z += mu * -std::log(1.0 - u01(rng));
      if (z < 0.0) { ++reflected; break; }
      if (z > tau) { ++transmitted; break; }
      // Henyey-Greenstein: the cosine of the deflection, then a uniform azimuth.
      const double cosT = henyeyGreensteinCosine(g, u01(rng));
      const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT)), phi = 2.0 * 3.14159265358979323846 * u01(rng);
      mu = mu * cosT + std::sqrt(std::max(0.0, 1.0 - mu * mu)) * sinT * std::cos(phi);
    }
  }
  return {double(reflected) / photons, double(transmitted) / photons};
}

TEST(Diffusion, SlabConservesEnergyAndItsNetFlux) {
  // The two-stream slab: what is reflected at the lit side and what leaves the other side (the
  // diffuse stream plus the direct beam) add up to the beam, and the net flux downwards (direct
  // plus diffuse away, less diffuse back) is the transmission at every depth: nothing is absorbed.
  for (double g : {0.0, 0.85}) {
    for (double tau : {0.3, 2.0, 10.0, 60.0}) {
      const double R = ref::diffuseFluxes(0.0, tau, g).y;
      const double T = ref::diffuseFluxes(tau, 0.0, g).x + std::exp(-tau);
      EXPECT_NEAR(R + T, 1.0, 1e-12) << g << " " << tau;
      EXPECT_NEAR(ref::diffuseFluxes(0.0, tau, g).x, 0.0, 1e-12) << "no diffuse light enters the lit side";
      EXPECT_NEAR(ref::diffuseFluxes(tau, 0.0, g).y, 0.0, 1e-12) << "none comes back through the other";
      for (double f : {0.25, 0.5, 0.75}) {
        const glm::dvec2 d = ref::diffuseFluxes(f * tau, (1.0 - f) * tau, g);
        EXPECT_NEAR(d.x + std::exp(-f * tau) - d.y, T, 1e-12) << g << " " << tau << " " << f;
      }
    }
  }
}

TEST(Diffusion, SlabMatchesMonteCarlo) {
  // Reflection and transmission of slabs as deep as the particles' columns (optical depth 5-60)
  // with the cloud's asymmetry, against a Monte Carlo of the same slab (20000 photons: a standard
  // error below 0.004). The two-stream approximation is not exact; kTwoStreamError bounds what it
  // was measured to miss here, with room for the Monte Carlo's noise.
  // At optical depth 5 the beam is not yet diffuse (measured 0.043); from 10 on it is (0.014).
  constexpr double kTwoStreamErrorThin = 0.05, kTwoStreamErrorDeep = 0.02;
  const double g = kDiffusionAsymmetry;
  for (double tau : {5.0, 10.0, 20.0, 40.0, 60.0}) {
    const auto [R, T] = monteCarloSlab(tau, g, 20000, 7);
    const double bound = tau < 10.0 ? kTwoStreamErrorThin : kTwoStreamErrorDeep;
    EXPECT_NEAR(ref::diffuseFluxes(0.0, tau, g).y, R, bound) << tau;
    EXPECT_NEAR(ref::diffuseFluxes(tau, 0.0, g).x + std::exp(-tau), T, bound) << tau;
    std::printf("slab tau %.0f: two-stream R %.3f T %.3f, Monte Carlo R %.3f T %.3f\n", tau,
                ref::diffuseFluxes(0.0, tau, g).y, ref::diffuseFluxes(tau, 0.0, g).x + std::exp(-tau), R, T);
  }
}

// A layer-wide cloud lit by a low sun: the slab along the sun (depth over mu0) transmits about
// the share of the beam that a slab of that depth lit at an angle does, and per unit area of the
// layer's base it carries mu0 of the beam's flux, which slabExitFactor gives. Measured
// (two-stream / Monte Carlo, transmitted share): mu0 0.5: 0.56/0.54, 0.24/0.26, 0.10/0.11 at
// vertical depth 5, 20, 60; mu0 0.25: 0.39/0.39, 0.14/0.19, 0.05/0.08. A tower whose column
// along the sun is short against its height keeps the beam's flux.
TEST(Diffusion, ObliqueSlabMatchesMonteCarlo) {
  const double g = 0.85;
  constexpr double kObliqueShare = 0.06;  // worst 0.053 (mu0 0.25, depth 20) + Monte Carlo noise
  for (double mu0 : {0.5, 0.25}) {
    for (double tau : {5.0, 20.0, 60.0}) {
      const double slant = tau / mu0;
      const double beamShare = ref::diffuseFluxes(slant, 0.0, g).x + std::exp(-slant);
      const double perLayerArea = beamShare * ref::slabExitFactor(mu0, slant, tau);
      EXPECT_NEAR(perLayerArea, mu0 * beamShare, 1e-12) << "a slab: mu0 of the beam's flux";
      const double T = monteCarloSlab(tau, g, 20000, 13, false, mu0).second;
      EXPECT_NEAR(perLayerArea / mu0, T, kObliqueShare) << mu0 << " " << tau;
    }
  }
  EXPECT_NEAR(ref::slabExitFactor(0.5, 2.0, 40.0), 1.0 - 0.5 * 0.025, 1e-12) << "a tower keeps nearly all";
  EXPECT_EQ(ref::slabExitFactor(1.0, 30.0, 30.0), 1.0) << "a high sun changes nothing";
}

TEST(Diffusion, AParticleAloneGetsNothingFromItsCloud) {
  // With no other particle in its column the cloud adds nothing to what the particle's own
  // tables give; under a deep cloud it gets the slab's transmitted light, and on top of one the
  // light the cloud below sends back, both more than the particle alone would.
  const double g = kDiffusionAsymmetry;
  for (double selfToward : {0.0, 1.0, 8.0})
    for (double selfAway : {0.0, 3.0})
      for (double leak : {1.0, 0.5, 0.0}) {
        const glm::dvec2 d = ref::cloudDiffuseFluxes(0.0, selfToward, selfAway, 0.0, 1.0, leak, g);
        EXPECT_NEAR(d.x, 0.0, 1e-12);
        EXPECT_NEAR(d.y, 0.0, 1e-12);
      }
  const double others = 30.0;
  const glm::dvec2 under = ref::cloudDiffuseFluxes(others, 2.0, 2.0, 0.0, std::exp(-others), 1.0, g);
  EXPECT_GT(under.x, 0.1) << "in the cloud's shadow, diffuse light still arrives";
  const glm::dvec2 onTop = ref::cloudDiffuseFluxes(0.0, 2.0, 2.0, others, 1.0, 1.0, g);
  EXPECT_GT(onTop.y, 0.5 * ref::diffuseFluxes(0.0, others, g).y);
  // Where more of the beam reaches the point than the column's depth lets through (the per-pixel
  // sunlight), the diffuse light away from the sun gives that much up: direct and diffuse
  // together stay the slab's, until the particle's own light alone (its LUTs' part, in the
  // direct beam) is more than the slab's, which then wins (0.5 and 1 here: the slab lets 0.317
  // through, the particle alone 0.264 at 0.3).
  const double slab = ref::diffuseFluxes(others + 2.0, 2.0, g).x + std::exp(-others - 2.0);
  for (double direct : {std::exp(-others), 0.01, 0.1, 0.3, 0.5, 1.0}) {
    const glm::dvec2 lit = ref::cloudDiffuseFluxes(others, 2.0, 2.0, 0.0, direct, 1.0, g);
    const double total = lit.x + ref::diffuseFluxes(2.0, 2.0, g).x * direct + direct * std::exp(-2.0);
    EXPECT_NEAR(total, std::max(slab, ref::diffuseFluxes(2.0, 2.0, g).x * direct + direct * std::exp(-2.0)), 1e-12) << direct;
  }
  // What leaves through the cloud's sides on the way goes from the cloud's diffuse light, not
  // the particle's own nor the beam: on top of a deep cloud (the particle's own share is large)
  // half the leak gives half the slab's light less the particle's alone.
  const glm::dvec2 leaked = ref::cloudDiffuseFluxes(0.0, 2.0, 2.0, others, 1.0, 0.5, g);
  const glm::dvec2 slabOnTop = ref::diffuseFluxes(2.0, 2.0 + others, g), alone = ref::diffuseFluxes(2.0, 2.0, g);
  EXPECT_GT(alone.x, 0.1);
  EXPECT_NEAR(leaked.x, std::max(0.5 * slabOnTop.x - alone.x, 0.0), 1e-12);
  EXPECT_NEAR(leaked.y, std::max(0.5 * slabOnTop.y - alone.y, 0.0), 1e-12);
  EXPECT_GT(leaked.y, 0.0);
  // Under a deep cloud with more of the beam arriving than the slab lets through, the beam's
  // excess comes off the leaked diffuse light whole.
  const glm::dvec2 beamy = ref::cloudDiffuseFluxes(5.0, 0.5, 2.0, 0.0, 0.3, 0.5, g);
  EXPECT_NEAR(beamy.x, 0.5 * ref::diffuseFluxes(5.5, 2.0, g).x + std::exp(-5.5) - 0.3 * std::exp(-0.5) -
                           0.3 * ref::diffuseFluxes(0.5, 2.0, g).x, 1e-12);
  EXPECT_GT(beamy.x, 0.01);
  // A viewer looking towards the sun sees the stream that travels away from it, and the other way.
  const glm::dvec3 toSun(0.0, 1.0, 0.0);
  EXPECT_NEAR(ref::diffuseRadianceTowards({1.0, 0.0}, toSun, toSun), 1.0 / 3.14159265358979323846, 1e-12);
  EXPECT_NEAR(ref::diffuseRadianceTowards({1.0, 0.0}, -toSun, toSun), 0.0, 1e-12);
}

// The collisions per unit optical depth along x in a conservative strip 0 <= z <= tauVertical
// (infinite in y, x >= 0, vacuum beyond) lit through its side x = 0 by a beam along +x, spread
// evenly over its height, with a Henyey-Greenstein phase of asymmetry g: proportional to the
// fluence. Bins of unit optical depth up to xMax (photons reaching it are stopped).
std::vector<double> monteCarloStripCollisions(double tauVertical, double g, int photons, uint64_t seed, int xMax) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<double> collisions(size_t(xMax), 0.0);
  for (int n = 0; n < photons; ++n) {
    glm::dvec3 p(0.0, 0.0, tauVertical * u01(rng)), d(1.0, 0.0, 0.0);
    for (;;) {
      p += d * -std::log(1.0 - u01(rng));
      if (p.x < 0.0 || p.z < 0.0 || p.z > tauVertical || p.x >= double(xMax)) break;
      collisions[size_t(p.x)] += 1.0;
      const double cosT = henyeyGreensteinCosine(g, u01(rng));
      const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT)), phi = 2.0 * 3.14159265358979323846 * u01(rng);
      // Deflect d by (cosT, phi) about itself.
      const glm::dvec3 a = std::abs(d.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0);
      const glm::dvec3 e1 = glm::normalize(glm::cross(d, a)), e2 = glm::cross(d, e1);
      d = glm::normalize(d * cosT + (e1 * std::cos(phi) + e2 * std::sin(phi)) * sinT);
    }
  }
  for (double& c : collisions) c /= photons;
  return collisions;
}

TEST(Diffusion, LightLeavesAStripThroughItsTopAndBase) {
  // The leak's rate (lateralLeakRate, without the fit DIFFUSION_LEAK that allows for the sun also
  // entering the top) is the lowest diffusion mode's along a strip lit through its side: the
  // fluence falls as exp(-pi (1 - g) x / ((1 - g) tauVertical + 2 x 0.7104)). Against a Monte
  // Carlo of the strip (collisions per unit depth, 40000 photons), fitted from one e-folding
  // length of that fall in to four, where the higher modes (3 x the rate) have died away. Measured: 1.3 % and 3.6 %
  // faster (optical depths 20 and 40); bounded at 8 % for the Monte Carlo's noise.
  constexpr double kStripRateError = 0.08;
  const double g = kDiffusionAsymmetry;
  for (double tauVertical : {20.0, 40.0}) {
    const double rate = ref::lateralLeakRate(0.0, tauVertical, g) / ref::DIFFUSION_LEAK;
    const double w = 1.0 / rate;  // the fluence's e-folding depth along the strip
    const int x0 = int(std::lround(w)), x1 = int(std::lround(4.0 * w));
    // Stopping photons is an absorbing end, which steepens the fall within a depth or two of it.
    const std::vector<double> c = monteCarloStripCollisions(tauVertical, g, 40000, 17, int(std::lround(7.0 * w)));
    // A least-squares line through log(collisions) over [x0, x1].
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const int n = x1 - x0 + 1;
    for (int x = x0; x <= x1; ++x) {
      ASSERT_GT(c[size_t(x)], 0.0) << tauVertical << " " << x;
      const double y = std::log(c[size_t(x)]), xm = x + 0.5;
      sx += xm; sy += y; sxx += xm * xm; sxy += xm * y;
    }
    const double measured = -(n * sxy - sx * sy) / (n * sxx - sx * sx);
    std::printf("strip of optical depth %.0f: the fluence falls at %.4f per unit depth, the leak's rate %.4f (ratio %.3f)\n", tauVertical,
                measured, rate, measured / rate);
    EXPECT_NEAR(measured / rate, 1.0, kStripRateError) << tauVertical;
  }
  // The rate follows the sun's run along the layer, and is nothing for a sun overhead.
  EXPECT_NEAR(ref::lateralLeakRate(0.6, 30.0, g), 0.8 * ref::lateralLeakRate(0.0, 30.0, g), 1e-12);
  EXPECT_NEAR(ref::lateralLeakRate(1.0, 30.0, g), 0.0, 1e-12);
}

TEST(Diffusion, DiffuseLightThroughASlab) {
  // Skylight through the cloud above a particle: the Eddington transmission for diffuse
  // incidence against a Monte Carlo of the same slab lit by a uniform sky (20000 photons).
  // Measured: 0.028 off at optical depth 5, 0.005 from 20 on; bounded with room for the noise.
  constexpr double kEddingtonErrorThin = 0.04, kEddingtonErrorDeep = 0.012;
  const double g = kDiffusionAsymmetry;
  EXPECT_DOUBLE_EQ(ref::diffuseTransmission(0.0, g), 1.0);
  for (double tau : {5.0, 20.0, 60.0}) {
    const double T = monteCarloSlab(tau, g, 20000, 11, true).second;
    EXPECT_NEAR(ref::diffuseTransmission(tau, g), T, tau < 10.0 ? kEddingtonErrorThin : kEddingtonErrorDeep) << tau;
    std::printf("diffuse slab tau %.0f: Eddington T %.3f, Monte Carlo %.3f\n", tau, ref::diffuseTransmission(tau, g), T);
  }
}

TEST(Diffusion, DistancesToTheUnitSphere) {
  EXPECT_NEAR(ref::distancesToUnitSphere({0.0, 0.0, 0.0}, {0.0, 0.0, 0.5}).x, 2.0, 1e-12);  // 1 / |d|
  const glm::dvec2 d = ref::distancesToUnitSphere({0.5, 0.0, 0.0}, {1.0, 0.0, 0.0});
  EXPECT_NEAR(d.x, 0.5, 1e-12);
  EXPECT_NEAR(d.y, 1.5, 1e-12);
  const glm::dvec2 off = ref::distancesToUnitSphere({0.0, 0.6, 0.0}, {1.0, 0.0, 0.0});
  EXPECT_NEAR(off.x, 0.8, 1e-12);
  EXPECT_NEAR(off.y, 0.8, 1e-12);
}

// ---- the particles' billowed outlines (shaders/lib/silhouette.glsl)

glm::dvec3 randomDirection(std::mt19937& rng) {
  std::normal_distribution<double> g;
  return glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
}

TEST(Silhouette, NoiseIsInRangeSeededAndLipschitz) {
  std::mt19937 rng(7);
  // Each octave is trilinear value noise with a C1 fade (slope at most 1.5 per lattice cell per
  // axis), so |grad| <= 1.5 sqrt 3 per cell; two octaves (2 F and F D, weights 2/3, 1/3), then the
  // 1.6 stretch.
  const double kLipschitz = 1.6 * 1.5 * std::sqrt(3.0) * outline::SIL_FREQUENCY * (2.0 + outline::SIL_DETAIL) / 3.0;
  double sum = 0.0, seedDifference = 0.0, worstSlope = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const glm::dvec3 p = randomDirection(rng);
    const double v = outline::silhouetteNoise(p, 12345u);
    ASSERT_GE(v, 0.0);
    ASSERT_LE(v, 1.0);
    ASSERT_EQ(v, outline::silhouetteNoise(p, 12345u));
    sum += v;
    seedDifference += std::abs(v - outline::silhouetteNoise(p, 54321u));
    const glm::dvec3 step = randomDirection(rng) * 1e-5;
    worstSlope = std::max(worstSlope, std::abs(outline::silhouetteNoise(p + step, 12345u) - v) / 1e-5);
  }
  std::printf("rim noise: mean %.3f, mean |difference| between seeds %.3f, steepest slope %.2f (bound %.2f)\n", sum / n,
              seedDifference / n, worstSlope, kLipschitz);
  EXPECT_NEAR(sum / n, 0.5, 0.05);
  EXPECT_GT(seedDifference / n, 0.1) << "another seed, another outline";
  EXPECT_LE(worstSlope, kLipschitz);
}

TEST(Silhouette, AnOutlineHasBillowsAndKeepsItsInterior) {
  // Around the outline (a great circle of the unit sphere): the moved rim goes in and out some
  // 4-16 times (SIL_FREQUENCY 2.5 cells per radius puts ~2 pi 2.5 / 2 lattice crossings on it).
  std::mt19937 rng(11);
  double crossings = 0.0, kept = 0.0;
  const int outlines = 200, steps = 720;
  for (int k = 0; k < outlines; ++k) {
    const glm::dvec3 a = randomDirection(rng);
    const glm::dvec3 b = glm::normalize(glm::cross(a, randomDirection(rng))), c = glm::cross(a, b);
    const uint32_t seed = uint32_t(rng());
    bool above = false;
    for (int s = 0; s <= steps; ++s) {
      const double phi = 2.0 * 3.14159265358979323846 * s / steps;
      const double v = outline::silhouetteNoise(b * std::cos(phi) + c * std::sin(phi), seed);
      if (s > 0 && (v > 0.5) != above) crossings += 0.5;
      above = v > 0.5;
      // The share of the disc's area kept along this direction: rho^2 from 0 to 1 is the area.
      for (int r = 0; r < 50; ++r) kept += outline::silhouetteCoverage(1.0 - (r + 0.5) / 50.0, v, outline::SIL_SOFTNESS, 1.0) / 50.0;
    }
  }
  crossings /= outlines;
  kept /= outlines * (steps + 1.0);
  std::printf("billows per outline %.1f; disc area kept %.3f\n", crossings, kept);
  EXPECT_GT(crossings, 4.0);
  EXPECT_LT(crossings, 16.0);
  // SIL_DEPTH 0.6 moves the rim in by 0.3 of the area for the mean noise (0.5), and the
  // transition is centred on the rim: 0.7 kept.
  EXPECT_NEAR(kept, 1.0 - 0.5 * outline::SIL_DEPTH, 0.03);
  // The interior is never touched, the geometric rim never kept, and lower noise erodes more.
  for (double v : {0.0, 0.3, 1.0}) {
    const double deepest = outline::SIL_DEPTH;  // rim measure e
    EXPECT_EQ(outline::silhouetteCoverage(deepest, v, outline::SIL_SOFTNESS, 1.0), 1.0);
    EXPECT_EQ(outline::silhouetteCoverage(deepest, v, outline::SIL_DEPTH, 0.3), 1.0);
    EXPECT_FALSE(outline::silhouetteNear(deepest + 1e-9));
    EXPECT_EQ(outline::silhouetteCoverage(0.0, v, outline::SIL_SOFTNESS, 1.0), 0.0);
    EXPECT_EQ(outline::silhouetteCoverage(0.0, v, outline::SIL_DEPTH, 0.0), 0.0);
  }
  for (double e = 0.0; e < 1.0; e += 0.01)
    EXPECT_LE(outline::silhouetteCoverage(e, 0.2, outline::SIL_SOFTNESS, 1.0),
              outline::silhouetteCoverage(e, 0.6, outline::SIL_SOFTNESS, 1.0));
  // A pixel wider than the softness widens the transition (no aliasing far away), up to SIL_DEPTH.
  EXPECT_EQ(outline::silhouetteSoftness(0.0), outline::SIL_SOFTNESS);
  EXPECT_NEAR(outline::silhouetteSoftness(0.1), outline::SIL_PIXELS * 0.1, 1e-12);
  EXPECT_EQ(outline::silhouetteSoftness(10.0), outline::SIL_DEPTH);
  EXPECT_EQ(outline::silhouetteDetail(0.1), 1.0);
  EXPECT_EQ(outline::silhouetteDetail(0.5), 0.0);
}

// The rim measure of a cut particle: the sphere's own where the base leaves the chord whole, the
// base's rim where it shortens the chord to nothing, and the middle untouched from above.
TEST(Silhouette, TheFlatBasesRimIsAnOutlineToo) {
  const double cut = -0.4;
  // The ray (unit dir) against the unit sphere cut at y = cut, as clouds/shading.glsl measures
  // it: (measure, rho^2), the measure negative when the ray misses the cut solid.
  auto measure = [&](glm::dvec3 origin, glm::dvec3 dir) {
    const double b = glm::dot(origin, dir), rho2 = glm::dot(origin, origin) - b * b;
    return glm::dvec2(outline::silhouetteRimOfRay(origin, dir, cut), rho2);
  };
  // A longer direction vector measures the same ray.
  EXPECT_NEAR(outline::silhouetteRimOfRay({0.2, 0.1, -3.0}, {0.0, 0.0, 7.0}, cut), 0.95, 1e-12);
  // Far above the base, and through the middle from straight above (the chord keeps 0.7 of the
  // sphere's): the sphere's own measure, untouched in the middle.
  EXPECT_NEAR(measure({0.0, 0.5, -5.0}, {0.0, 0.0, 1.0}).x, 0.75, 1e-9);
  EXPECT_GE(measure({0.0, 5.0, 0.0}, {0.0, -1.0, 0.0}).x, outline::SIL_DEPTH);
  // Looking 20 degrees up at the base across its far rim: rays that the base cuts short while
  // they pass well inside the sphere (rho^2 < 0.5) are measured near the outline, 0.15 nearer
  // than the sphere's measure at least; along the way the measure changes continuously.
  const glm::dvec3 view(std::cos(0.349), std::sin(0.349), 0.0), across(view.y, -view.x, 0.0);
  double previous = -1.0;
  int nearTheBaseRim = 0;
  for (double k = -1.5; k < 1.5; k += 0.005) {
    const glm::dvec2 m = measure(-view * 5.0 + across * k, view);
    if (m.x < 0.0) continue;
    if (previous >= 0.0) {
      EXPECT_LE(std::abs(m.x - previous), 0.05) << k;
    }
    previous = m.x;
    if (m.y < 0.5 && m.x < 1.0 - m.y - 0.15) ++nearTheBaseRim;
  }
  EXPECT_GT(nearTheBaseRim, 3) << "the base's far rim is an outline";
}

// A flattened particle seen edge-on (800 m wide, 200 m tall, 6 km away, with pixels of 3 mrad,
// the particle pass's at 1280 x 720 and half resolution): across its top and bottom the rim
// measure changes by ~0.17 per pixel, so a transition sized from the particle's mean radius
// (0.135 wide in e, the shader's width before silhouetteRimStep) rose within a pixel and drew
// the outline in stair steps. With the width from the step to the neighbours the shader looks
// at (silhouettePixelSide), an edge must cross at least kMinPartialPixelsPerEdge pixels of
// partial coverage on average, over 16 positions of the pixel grid, the outline's deepest, mean
// and shallowest rim, and the top and bottom edges: measured 1.11 (worst pixel-to-pixel step
// 0.91: a smoothstep 1.5 steps wide rises by up to ~0.85 in one), 0.67 with the mean-radius
// width (worst step 1.00). (Uncut: a flat base seen exactly edge-on is a straight line along
// the pixel rows, which no width can soften.)
TEST(Silhouette, TheTransitionIsWiderThanAPixelAcrossAFlatParticleSeenEdgeOn) {
  constexpr double kMinPartialPixelsPerEdge = 1.0;
  const glm::dvec3 radii(800.0, 200.0, 800.0), centre(0.0, 0.0, 6000.0);
  const double pixel_rad = 0.003, cut = -1.0, meanRadiusWidth = 0.135;
  auto unit = [&](glm::dvec3 v) { return v / radii; };
  const glm::dvec3 origin = unit(-centre);
  int partial = 0, partialMeanRadius = 0, edges = 0;
  double worst = 0.0, worstMeanRadius = 0.0;
  for (int offset = 0; offset < 16; ++offset)
    for (double n : {0.0, 0.5, 1.0}) {
      double previous = 0.0, previousOld = 0.0;
      for (int k = 0; k < 40; ++k) {
        // Downwards across the image column through the particle's middle, over both edges.
        const double angle = 0.045 - (k + offset / 16.0) * pixel_rad;
        const glm::dvec3 dir(0.0, std::sin(angle), std::cos(angle));
        const double e = std::max(outline::silhouetteRimOfRay(origin, unit(dir), cut), 0.0);
        const double step = outline::silhouetteRimStep(origin, e, unit(dir + outline::silhouettePixelSide(dir, 0) * pixel_rad),
                                                       unit(dir + outline::silhouettePixelSide(dir, 1) * pixel_rad), cut);
        const double coverage = e > 0.0 ? outline::silhouetteCoverage(e, n, outline::silhouetteSoftness(step), 1.0) : 0.0;
        const double old = e > 0.0 ? outline::silhouetteCoverage(e, n, meanRadiusWidth, 1.0) : 0.0;
        partial += coverage > 0.05 && coverage < 0.95;
        partialMeanRadius += old > 0.05 && old < 0.95;
        if (k > 0) {
          worst = std::max(worst, std::abs(coverage - previous));
          worstMeanRadius = std::max(worstMeanRadius, std::abs(old - previousOld));
        }
        previous = coverage, previousOld = old;
      }
      edges += 2;
    }
  const double perEdge = double(partial) / edges, perEdgeMeanRadius = double(partialMeanRadius) / edges;
  std::printf("edge-on outline: %.2f partial pixels per edge, worst coverage step %.3f (with the mean-radius width %.2f, %.3f)\n",
              perEdge, worst, perEdgeMeanRadius, worstMeanRadius);
  EXPECT_GE(perEdge, kMinPartialPixelsPerEdge);
  EXPECT_LT(perEdgeMeanRadius, kMinPartialPixelsPerEdge) << "the case no longer tells the widths apart";
}

// What a particle covers must not depend on the resolution it is drawn at: as the pixel grows
// the billows give way to their mean and the transition widens about the rim, and the disc area
// kept stays within kAreaDrift of the finest (a panorama and a cube map of one scene, drawn with
// different pixel sizes, must show the same clouds: GoldenEnvironment.OpenExrsEnvmapTool...).
TEST(Silhouette, TheAreaKeptDoesNotDependOnThePixelSize) {
  constexpr double kAreaDrift = 0.03;
  std::mt19937 rng(5);
  std::vector<std::pair<uint32_t, glm::dvec3>> rays;
  for (int i = 0; i < 4000; ++i) rays.push_back({uint32_t(rng()), randomDirection(rng)});
  double finest = -1.0;
  // The unit sphere seen from 100 radii along +z; each sample is a ray through the disc at
  // rho^2 = (r + 0.5) / 100 (equal areas), its transition as wide as the shader makes it from
  // the step to the neighbouring pixels' rays.
  const glm::dvec3 origin(0.0, 0.0, -100.0);
  for (double pixel : {0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0}) {
    const double detail = outline::silhouetteDetail(pixel), pixel_rad = pixel / 100.0;
    double kept = 0.0;
    int k = 0;
    for (const auto& [seed, d] : rays) {
      const double n = outline::silhouetteNoise(d, seed), phi = 2.399963 * k++;
      for (int r = 0; r < 100; ++r) {
        const double rho = std::sqrt((r + 0.5) / 100.0);
        const glm::dvec3 dir = glm::normalize(glm::dvec3(rho * std::cos(phi), rho * std::sin(phi), 0.0) - origin);
        const double e = std::max(outline::silhouetteRimOfRay(origin, dir, -1.0), 0.0);
        const double step = outline::silhouetteRimStep(origin, e, dir + outline::silhouettePixelSide(dir, 0) * pixel_rad,
                                                       dir + outline::silhouettePixelSide(dir, 1) * pixel_rad, -1.0);
        kept += outline::silhouetteCoverage(e, n, outline::silhouetteSoftness(step), detail) / 100.0;
      }
    }
    kept /= double(rays.size());
    if (finest < 0.0) finest = kept;
    std::printf("pixel %.2f radii: area kept %.3f\n", pixel, kept);
    EXPECT_NEAR(kept, finest, kAreaDrift) << pixel;
  }
}

TEST(LightOcclusion, ParticlesShadowWhatIsBelowThemTowardsTheSun) {
  // Two spheres stacked vertically, sun overhead: the lower one is in the upper one's shadow, by
  // exactly the upper one's optical depth along the vertical chord through its centre (diameter
  // 2r, mean density kMeanChordDensity); the upper one has the lower one's behind it, away from
  // the sun. A neighbour along the sun is never smoothed in (its depth holds this particle's own
  // chord), so a top stays unshadowed however close the particle under it is.
  const float r = 200.0f, sigma = 0.01f;
  const double chord = sigma * kMeanChordDensity * 2.0 * r;
  for (float gap_m : {700.0f, 500.0f}) {
    std::vector<lut::gpu::CloudParticle> ps = {sphereAt({0, 1000, 0}, r, sigma), sphereAt({0, 1000 + gap_m, 0}, r, sigma),
                                               sphereAt({5000, 1000, 0}, r, sigma)};
    computeLightOcclusion(ps, {0, 1, 0}, 300.0);
    EXPECT_NEAR(ps[1].extra.z, 0.0f, 1e-6f) << "nothing above the top one, " << gap_m;
    EXPECT_NEAR(ps[2].extra.z, 0.0f, 1e-6f) << "nothing above the lone one";
    EXPECT_NEAR(ps[0].extra.z, chord, 1e-5) << gap_m;
    EXPECT_NEAR(ps[1].extra.w, chord, 1e-5) << gap_m;
    EXPECT_NEAR(ps[0].extra.w, 0.0f, 1e-6f) << "nothing below the bottom one, " << gap_m;
    EXPECT_NEAR(ps[2].extra.w, 0.0f, 1e-6f);
  }
  // With the sun below the horizon side (from below), the roles swap.
  std::vector<lut::gpu::CloudParticle> qs = {sphereAt({0, 1000, 0}, r, sigma), sphereAt({0, 1700, 0}, r, sigma)};
  computeLightOcclusion(qs, {0, -1, 0}, 300.0);
  EXPECT_NEAR(qs[0].extra.z, 0.0f, 1e-6f);
  EXPECT_NEAR(qs[1].extra.z, chord, 1e-5);
}

TEST(LightOcclusion, TheVerticalColumnIsWalkedForSkylight) {
  // With the sun low in the east, the stacked pair casts no sunlight shadow on itself, but the
  // lower one is under the upper one's chord for skylight (column.x) and the upper one above
  // the lower one's for the light from the ground (column.y).
  const float r = 200.0f, sigma = 0.01f;
  const double chord = sigma * kMeanChordDensity * 2.0 * r;
  std::vector<lut::gpu::CloudParticle> ps = {sphereAt({0, 1000, 0}, r, sigma), sphereAt({0, 1700, 0}, r, sigma)};
  computeLightOcclusion(ps, {1, 0, 0}, 300.0);
  EXPECT_NEAR(ps[0].extra.z, 0.0f, 1e-6f);
  EXPECT_NEAR(ps[1].extra.z, 0.0f, 1e-6f);
  EXPECT_NEAR(ps[0].column.x, chord, 1e-5);
  EXPECT_NEAR(ps[0].column.y, 0.0f, 1e-6f);
  EXPECT_NEAR(ps[1].column.x, 0.0f, 1e-6f);
  EXPECT_NEAR(ps[1].column.y, chord, 1e-5);
}

TEST(LightOcclusion, OverlappingParticlesShadowEachOtherBothWays) {
  // Two spheres whose centres are 10 m apart along the sun: from either centre the other sphere
  // reaches r + 10 m on its own side and r - 10 m on the other, and both directions must count
  // it, whichever side its centre is on. Within the smoothing band of each other (less than
  // half their summed radii apart along the sun), each then gets its own raw depth (weight 2)
  // averaged with the other's (weight exp(-distance / radius)).
  const float r = 200.0f, sigma = 0.01f;
  std::vector<lut::gpu::CloudParticle> ps = {sphereAt({0, 1000, 0}, r, sigma), sphereAt({0, 1010, 0}, r, sigma)};
  computeLightOcclusion(ps, {0, 1, 0}, 300.0);
  const double k = sigma * kMeanChordDensity, w = std::exp(-10.0 / r);
  const double far = k * (r + 10.0), nearSide = k * (r - 10.0);  // raw: the other's reach beyond a centre
  const double own = (2.0 * far + w * nearSide) / (2.0 + w), other = (2.0 * nearSide + w * far) / (2.0 + w);
  EXPECT_NEAR(ps[0].extra.z, own, 1e-5) << "the lower one: the upper reaches r + 10 above its centre";
  EXPECT_NEAR(ps[0].extra.w, other, 1e-5) << "and r - 10 below";
  EXPECT_NEAR(ps[1].extra.z, other, 1e-5);
  EXPECT_NEAR(ps[1].extra.w, own, 1e-5);
}

TEST(LightOcclusion, SmoothsShadowsOverNeighboursBesideEachOther) {
  // Two overlapping spheres side by side under the sun, one with a smaller third above it that
  // misses the other's column: the shadowed one is lit a little by its neighbour's light and the
  // neighbour shaded a little (soft shadow edges), the order staying the same.
  const float r = 200.0f, sigma = 0.01f;
  // Unsmoothed, upwards: 0 crosses the third (200 m) and the part of 1 above its centre
  // (sqrt(200^2 - 180^2) = 87 m); 1 crosses only that part of 0.
  const double perMetre = sigma * kMeanChordDensity, half = std::sqrt(200.0 * 200.0 - 180.0 * 180.0);
  const double raw0 = perMetre * (200.0 + half), raw1 = perMetre * half;
  std::vector<lut::gpu::CloudParticle> ps = {sphereAt({0, 1000, 0}, r, sigma), sphereAt({180, 1000, 0}, r, sigma),
                                             sphereAt({0, 1700, 0}, 100.0f, sigma)};
  computeLightOcclusion(ps, {0, 1, 0}, 600.0);
  // Each takes the other's depth with weight exp(-180 / 200) = 0.41 against its own 2 (17 %);
  // at least 5 % of the difference must move, whatever the tapers do at the edges.
  EXPECT_LT(ps[0].extra.z, raw0 - 0.05 * (raw0 - raw1));
  EXPECT_GT(ps[1].extra.z, raw1 + 0.05 * (raw0 - raw1));
  EXPECT_GT(ps[0].extra.z, ps[1].extra.z);
}

// The exit factor (column.w, Diffusion.ObliqueSlabMatchesMonteCarlo): in the middle of a
// layer-wide cloud under a 30 degree sun its diffuse light per unit area is about mu0 = 0.5 of the
// beam's; in the middle of a tower it keeps nearly all of it.
TEST(LightOcclusion, StoresTheExitFactorOfEachParticle) {
  const float r = 200.0f, sigma = 0.05f;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(std::cos(0.5236), std::sin(0.5236), 0.0));
  std::vector<lut::gpu::CloudParticle> layer;
  for (int i = -15; i <= 15; ++i)
    for (int j = -15; j <= 15; ++j) layer.push_back(sphereAt({300.0f * i, 1000.0f, 300.0f * j}, r, sigma));
  computeLightOcclusion(layer, toSun, 300.0);
  const float middle = layer[15 * 31 + 15].column.w;
  std::vector<lut::gpu::CloudParticle> tower;
  for (int k = 0; k < 8; ++k) tower.push_back(sphereAt({0.0f, 1000.0f + 300.0f * k, 0.0f}, r, sigma));
  computeLightOcclusion(tower, toSun, 300.0);
  const float towerMiddle = tower[4].column.w;
  std::printf("exit factor: middle of a layer %.3f, middle of a tower %.3f\n", middle, towerMiddle);
  EXPECT_NEAR(middle, 0.5, 0.1);
  EXPECT_GT(towerMiddle, 0.9f);
  for (const auto& p : layer) {
    EXPECT_GE(p.column.w, 0.5f - 1e-6f);
    EXPECT_LE(p.column.w, 1.0f);
  }
}

TEST(LightOcclusion, DeterministicOnAFullField) {
  const CloudSettings s = settings(0.7);
  auto a = buildParticles(s, {0, 2, 0}), b = a;
  computeLightOcclusion(a, glm::normalize(glm::dvec3(0.3, 0.8, -0.2)), 300.0);
  computeLightOcclusion(b, glm::normalize(glm::dvec3(0.3, 0.8, -0.2)), 300.0);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])), 0);
  int shadowed = 0;
  for (const auto& p : a) {
    EXPECT_GE(p.extra.z, 0.0f);
    EXPECT_GE(p.extra.w, 0.0f);
    EXPECT_TRUE(std::isfinite(p.extra.z) && std::isfinite(p.extra.w));
    shadowed += p.extra.z > 0.1f;
  }
  EXPECT_GT(shadowed, 0) << "a 70 % cover casts shadows on itself";
}

// The light-space tiles only choose which particles a walk or the smoothing tries: every particle
// that can reach a ray or a neighbour is in the tile's list, and the ones that cannot add exact
// zeros. So the tile size is a speed setting (the renderer uses twice the inner cell), and the
// results must be the same bytes at any size.
TEST(LightOcclusion, TheTileSizeChangesNothing) {
  const CloudSettings s = settings(0.7);
  const auto field = buildParticles(s, {0, 2, 0});
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.8, -0.2));
  auto reference = field;
  computeLightOcclusion(reference, toSun, 300.0);
  for (double tile_m : {150.0, 600.0, 1200.0, 5000.0}) {
    auto other = field;
    computeLightOcclusion(other, toSun, tile_m);
    EXPECT_EQ(std::memcmp(other.data(), reference.data(), other.size() * sizeof(other[0])), 0) << tile_m << " m tiles";
  }
}

}  // namespace
}  // namespace cumulus::clouds

#include "common/base64.hpp"
#include "image/png.hpp"

namespace cumulus::clouds {
namespace {

// A binary weather map: covered in the west half, clear in the east half.
std::string halfMapBase64() {
  image::FloatImage img(32, 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      float* p = img.pixel(x, y);
      p[0] = p[1] = p[2] = x < 16 ? 1.0f : 0.0f;
      p[3] = 1.0f;
    }
  image::ToneMapSettings t;
  t.curve = image::ToneCurve::Linear;
  t.dither = false;
  auto png = image::encodePng(img, t, {});
  return png.ok() ? base64Encode(*png) : std::string();
}

TEST(WeatherMap, TheMapDecidesWhereCloudsAre) {
  auto map = decodeWeatherMap(halfMapBase64(), {20000.0, 20000.0});
  ASSERT_TRUE(map.ok()) << map.error().message;
  CloudSettings s = settings(0.5);
  s.weatherMap = *map;
  double west = 0.0, east = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double z = -9000.0 + 90.0 * i;
    west += coverageAt(s, {-5000.0, z});  // map column 8: covered
    east += coverageAt(s, {5000.0, z});   // map column 24: clear
  }
  EXPECT_GT(west, 50.0);
  EXPECT_LT(east, 1.0);
  // The map repeats beyond its extent.
  EXPECT_NEAR(map->sample({-5000.0, 0.0}), map->sample({-5000.0 + 20000.0, 0.0}), 1e-12);
}

TEST(WeatherMap, BadImagesAreRejectedWithTheReason) {
  EXPECT_FALSE(decodeWeatherMap("not base64 !!", {1000, 1000}).ok());
  const auto notPng = decodeWeatherMap(base64Encode({1, 2, 3, 4, 5, 6}), {1000, 1000});
  ASSERT_FALSE(notPng.ok());
  EXPECT_NE(notPng.error().message.find("PNG"), std::string::npos);
}

TEST(Base64, RoundTripsAndRejectsGarbage) {
  for (size_t n : {0u, 1u, 2u, 3u, 4u, 5u, 100u}) {
    std::vector<uint8_t> bytes(n);
    for (size_t i = 0; i < n; ++i) bytes[i] = uint8_t(i * 37 + 11);
    const auto back = base64Decode(base64Encode(bytes));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, bytes);
  }
  EXPECT_EQ(base64Encode({'M', 'a', 'n'}), "TWFu");
  EXPECT_FALSE(base64Decode("TW=Fu").has_value());
  EXPECT_FALSE(base64Decode("T$Fu").has_value());
}

TEST(TileLists, EveryCoveredPixelIsInItsTileInOrderAndTheRectanglesAreTight) {
  const glm::ivec2 size(96, 64);
  const int tile = 8;
  glm::dmat4 proj = glm::perspectiveRH_ZO(glm::radians(50.0), double(size.x) / size.y, 1.0, 1e6);
  proj[1][1] *= -1.0;
  const glm::dmat4 clipFromView = proj * glm::lookAtRH(glm::dvec3(0.0), glm::dvec3(0.3, 0.1, -1.0), glm::dvec3(0.0, 1.0, 0.0));
  const glm::dmat4 viewFromClip = glm::inverse(clipFromView);
  lut::Pcg32 rng(3);
  std::vector<lut::gpu::CloudParticle> ps;
  for (int i = 0; i < 60; ++i) {
    // Around the view direction, some near (even around the camera), some behind, some off screen.
    const glm::dvec3 c(rng.uniform() * 40.0 - 20.0, rng.uniform() * 30.0 - 15.0, -(rng.uniform() * 60.0 - 8.0));
    const double angle = rng.uniform() * 6.283;
    const glm::dvec3 ax(std::cos(angle), 0.0, std::sin(angle)), ay(0.0, 1.0, 0.0);
    const glm::dvec3 az = glm::cross(ax, ay);
    lut::gpu::CloudParticle p{};
    p.centre_m = glm::vec4(glm::vec3(c), 1.0f);
    p.axisX = glm::vec4(glm::vec3(ax), float(1.0 + 4.0 * rng.uniform()));
    p.axisY = glm::vec4(glm::vec3(ay), float(1.0 + 3.0 * rng.uniform()));
    p.axisZ = glm::vec4(glm::vec3(az), float(1.0 + 4.0 * rng.uniform()));
    ps.push_back(p);
  }
  const TileLists t = binParticles(ps, glm::mat4(clipFromView), size, tile);
  ASSERT_EQ(t.offsets.size(), size_t(t.tilesX * t.tilesY + 1));
  for (int k = 0; k < t.tilesX * t.tilesY; ++k)
    for (uint32_t j = t.offsets[size_t(k)] + 1; j < t.offsets[size_t(k) + 1]; ++j)
      EXPECT_LT(t.particles[j - 1], t.particles[j]) << "tile " << k << " keeps the particles' order";
  auto inTile = [&](int tx, int ty, uint32_t i) {
    const size_t k = size_t(ty * t.tilesX + tx);
    return std::find(t.particles.begin() + t.offsets[k], t.particles.begin() + t.offsets[k + 1], i) !=
           t.particles.begin() + t.offsets[k + 1];
  };
  int covered = 0, spare = 0, tiles = 0;
  for (uint32_t i = 0; i < ps.size(); ++i) {
    const auto& p = ps[i];
    glm::ivec2 lo(1 << 20), hi(-1);
    for (int y = 0; y < size.y; ++y)
      for (int x = 0; x < size.x; ++x) {
        const glm::dvec4 h = viewFromClip * glm::dvec4((x + 0.5) / size.x * 2.0 - 1.0, (y + 0.5) / size.y * 2.0 - 1.0, 0.5, 1.0);
        const glm::dvec3 dir = glm::normalize(glm::dvec3(h) / h.w);
        glm::dvec3 q, dq;
        const glm::vec4 axes[3] = {p.axisX, p.axisY, p.axisZ};
        for (int a = 0; a < 3; ++a) {
          q[a] = glm::dot(-glm::dvec3(glm::vec3(p.centre_m)), glm::dvec3(glm::vec3(axes[a]))) / axes[a].w;
          dq[a] = glm::dot(dir, glm::dvec3(glm::vec3(axes[a]))) / axes[a].w;
        }
        const double A = glm::dot(dq, dq), B = glm::dot(q, dq), C = glm::dot(q, q) - 1.0;
        if (B * B - A * C <= 0.0 || (-B + std::sqrt(B * B - A * C)) / A <= 0.0) continue;  // misses, or behind
        ++covered;
        EXPECT_TRUE(inTile(x / tile, y / tile, i)) << "particle " << i << " covers pixel (" << x << ", " << y << ")";
        lo = glm::min(lo, glm::ivec2(x, y) / tile);
        hi = glm::max(hi, glm::ivec2(x, y) / tile);
      }
    // Tight: a particle in front of the camera plane is listed at most one tile beyond the tiles
    // its pixels touch on each side.
    if (hi.x < 0) continue;
    for (int ty = 0; ty < t.tilesY; ++ty)
      for (int tx = 0; tx < t.tilesX; ++tx)
        if (inTile(tx, ty, i)) {
          ++tiles;
          const bool near = tx >= lo.x - 1 && tx <= hi.x + 1 && ty >= lo.y - 1 && ty <= hi.y + 1;
          if (!near) ++spare;
        }
  }
  EXPECT_GT(covered, 2000);
  EXPECT_LT(spare, tiles / 10) << "only particles reaching the camera plane may cover every tile";
}


TEST(CoverageGrid, WorldAlignedSoMovingTheCameraMovesNoTexel) {
  CloudSettings s = settings(0.5);
  const CoverageGrid a = coverageGrid(s, {100.0, 2.0, -40.0}, 32, 1000.0);
  const CoverageGrid b = coverageGrid(s, {1130.0, 2.0, 2950.0}, 32, 1000.0);  // one texel east, three south
  EXPECT_EQ(b.origin_m - a.origin_m, glm::dvec2(1000.0, 3000.0));
  // Away from the edges (where the prefilter clamps), the same world texel has the same value.
  for (int y = 6; y < 30; ++y)
    for (int x = 4; x < 30; ++x)
      EXPECT_EQ(a.values[size_t(y) * 32 + size_t(x)], b.values[size_t(y - 3) * 32 + size_t(x - 1)]) << x << ", " << y;
  // The prefilter keeps the mean coverage (it is a weighted average) and smooths it.
  double mean = 0.0, raw = 0.0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      mean += a.values[size_t(y) * 32 + size_t(x)];
      raw += coverageAt(s, a.origin_m + (glm::dvec2(x, y) + 0.5) * 1000.0);
    }
  EXPECT_NEAR(mean / 1024.0, raw / 1024.0, 0.03);
  EXPECT_GT(flatLayerOpticalThickness(s), 1.0);
}

TEST(SunShadowMap, AParticleShadowsTheAirBelowItByItsChord) {
  // The sun at the zenith, one sphere of radius 400 m centred 1500 m above the camera.
  lut::gpu::CloudParticle p{};
  p.centre_m = glm::vec4(0.0f, 1500.0f, 0.0f, 0.02f);
  p.axisX = glm::vec4(1.0f, 0.0f, 0.0f, 400.0f);
  p.axisY = glm::vec4(0.0f, 1.0f, 0.0f, 400.0f);
  p.axisZ = glm::vec4(0.0f, 0.0f, 1.0f, 400.0f);
  const SunShadowMap m = computeSunShadowMap({p}, {0.0, 1.0, 0.0}, {50.0, 2.0, 50.0}, 64, 100.0);
  // Where the texel centre is: its sun ray's distance from the sphere's axis.
  int shaded = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const glm::dvec2 uv = m.origin_m + (glm::dvec2(x, y) + 0.5) * 100.0;
      const glm::dvec3 point = uv.x * m.axisU + uv.y * m.axisV;  // camera-relative, on the plane through the camera
      const double off = glm::length(glm::dvec2(point.x, point.z));
      const glm::vec4 t = m.texels[size_t(y) * 64 + size_t(x)];
      if (off >= 400.0) {
        EXPECT_EQ(t.x, 1.0f) << x << ", " << y;
        continue;
      }
      ++shaded;
      const double chord = 2.0 * std::sqrt(400.0 * 400.0 - off * off);
      EXPECT_NEAR(t.x, std::exp(-0.02 * kMeanChordDensity * chord), 1e-4);
      EXPECT_NEAR(t.y, (1500.0 - 0.5 * chord) * 1e-3, 1e-4);  // the span on the sun ray, km
      EXPECT_NEAR(t.z, (1500.0 + 0.5 * chord) * 1e-3, 1e-4);
    }
  EXPECT_GT(shaded, 40);  // pi 4^2 texels of 100 m
  // World-aligned: the corner sits on a multiple of the texel in world light-space coordinates.
  const glm::dvec3 cam(50.0, 2.0, 50.0);
  const double u = m.origin_m.x + glm::dot(cam, m.axisU), v = m.origin_m.y + glm::dot(cam, m.axisV);
  EXPECT_NEAR(u / 100.0, std::round(u / 100.0), 1e-9);
  EXPECT_NEAR(v / 100.0, std::round(v / 100.0), 1e-9);
}

namespace sundepthtest {
glm::dvec3 toParticleUnits(const lut::gpu::CloudParticle& p, glm::dvec3 v) {
  return {glm::dot(v, glm::dvec3(glm::vec3(p.axisX))) / p.axisX.w, glm::dot(v, glm::dvec3(glm::vec3(p.axisY))) / p.axisY.w,
          glm::dot(v, glm::dvec3(glm::vec3(p.axisZ))) / p.axisZ.w};
}
// The optical depth from the sun down to coordinate s along the ray through (u, v) of `m`,
// summed over every particle's chord above its flat base (the exact value the knots sample).
double bruteTau(const std::vector<lut::gpu::CloudParticle>& ps, const SunDepthMap& m, glm::dvec3 toSun, glm::dvec2 uv, double s) {
  double tau = 0.0;
  const glm::dvec3 origin = uv.x * m.axisU + uv.y * m.axisV + s * toSun;
  for (const auto& p : ps) {
    const glm::dvec3 c(glm::vec3(p.centre_m));
    const glm::dvec3 q = toParticleUnits(p, origin - c), dq = toParticleUnits(p, toSun);
    const sundepth::CutSphereChord chord = sundepth::cutSphereChord(q, dq, double(p.extra.y));
    if (chord.rho2 >= 1.0 || chord.levelBelow) continue;
    const double t0 = std::max(chord.t0, 0.0), t1 = chord.t1;
    if (t1 > t0) tau += double(p.centre_m.w) * kMeanChordDensity * (t1 - t0);
  }
  return tau;
}
glm::dvec2 texelCentre(const SunDepthMap& m, int x, int y) { return m.origin_m + (glm::dvec2(x, y) + 0.5) * m.texel_m; }
}  // namespace sundepthtest

// One tilted ellipsoid cut by its flat base: along each texel's ray the depth is linear over the
// chord and flat below it, so the map reads it exactly (to the float rounding of the stored
// coordinates, within 2 mm at these distances: kFloatTau of depth), above, inside and below the
// particle, except that it reads 0 until the depth reaches SUN_DEPTH_TOP_TAU.
TEST(SunDepthMap, ReadsOneParticlesColumnExactly) {
  using namespace sundepthtest;
  constexpr double kFloatTau = 1e-3;
  lut::gpu::CloudParticle p{};
  const glm::dvec3 ax = glm::normalize(glm::dvec3(1.0, 0.0, 0.3)), ay(0.0, 1.0, 0.0), az = glm::cross(ax, ay);
  p.centre_m = glm::vec4(300.0f, 1800.0f, -2000.0f, 0.06f);
  p.axisX = glm::vec4(glm::vec3(ax), 500.0f);
  p.axisY = glm::vec4(glm::vec3(ay), 300.0f);
  p.axisZ = glm::vec4(glm::vec3(az), 350.0f);
  p.extra = glm::vec4(0.0f, -0.4f, 0.0f, 0.0f);  // the base at 0.4 of the vertical radius below the centre
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.4, 0.5, -0.7));
  const SunDepthMap m = computeSunDepthMap({p}, toSun, {0.0, 2.0, 0.0}, 96, 40.0);
  int hit = 0, thin = 0, checked = 0;
  for (int y = 0; y < m.size; ++y)
    for (int x = 0; x < m.size; ++x) {
      const glm::vec4 texel = m.texels[size_t(y) * size_t(m.size) + size_t(x)];
      const glm::vec4 lower = m.texels[size_t(m.size + y) * size_t(m.size) + size_t(x)];
      const glm::dvec2 uv = texelCentre(m, x, y);
      const double total = bruteTau({p}, m, toSun, uv, -1e5);
      if (total < sundepth::SUN_DEPTH_TOP_TAU) {
        EXPECT_EQ(texel.x, float(-sundepth::SUN_DEPTH_EMPTY)) << x << ", " << y;
        EXPECT_NEAR(texel.w, total, kFloatTau);
        continue;
      }
      ++hit;
      if (total < sundepth::sunDepthKnotTau(2)) ++thin;
      EXPECT_NEAR(texel.w, total, kFloatTau);
      // From 1 km above the top to 3 km below it (well below the bottom).
      for (double s = double(texel.x) + 1000.0; s > double(texel.x) - 3000.0; s -= 37.0) {
        const double exact = bruteTau({p}, m, toSun, uv, s), read = sundepth::sunDepthTau(glm::dvec4(texel), glm::dvec4(lower), s);
        const double top = exact <= sundepth::SUN_DEPTH_TOP_TAU + kFloatTau ? exact : 0.0;  // read as 0
        ASSERT_NEAR(read, exact, top + kFloatTau) << x << ", " << y << " s " << s;
        ++checked;
      }
    }
  EXPECT_GT(hit, 200);
  EXPECT_GT(thin, 20);  // columns under one knot or both, near the outline
  EXPECT_GT(checked, 30000);
}

// A real cloud field: at its knots every column's depth is the knot's value (the event walk
// finds the crossings exactly), and its whole depth is the sum of its chords; between knots the
// linear reading is off where chords start or end, and the sunlight it gives, exp(-tau), stays
// within kTransmittanceError of the exact one (kMeanTransmittanceError on average where it is
// partly through). Measured: worst 0.17 over 35 500 points, mean 0.0033 over the 1923 of them
// where tau is 0.05-5 (worst 0.57 while the top was where the first chord starts: a grazing tip
// high above made the gap below it read as shadow).
TEST(SunDepthMap, MatchesTheParticlesOpticalDepthOverACloudField) {
  using namespace sundepthtest;
  constexpr double kKnotTau = 2e-3;  // float coordinates (2 mm x extinctions up to 0.1 per m) and the sums
  constexpr double kTransmittanceError = 0.25;
  constexpr double kMeanTransmittanceError = 0.006;
  // Deeper in, the depth itself (the light diffusing through the column takes it, lib/diffusion.glsl):
  // measured 0.010 of itself on average for tau 5-100; 0.10 with knots to 3 only (the last
  // segment extended).
  constexpr double kMeanDeepError = 0.02;
  CloudSettings s = settings(0.6);
  const glm::dvec3 cam(0.0, 2.0, 0.0);
  std::vector<lut::gpu::CloudParticle> ps = buildParticles(s, cam);
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.35, -0.9));
  const SunDepthMap m = computeSunDepthMap(ps, toSun, cam, 128, 100.0);
  // The particles that can reach the map (the brute force needs no more).
  std::vector<lut::gpu::CloudParticle> near;
  for (const auto& p : ps) {
    const glm::dvec3 c(glm::vec3(p.centre_m));
    const double r = std::max({p.axisX.w, p.axisY.w, p.axisZ.w});
    const glm::dvec2 uv(glm::dot(c, m.axisU) - m.origin_m.x, glm::dot(c, m.axisV) - m.origin_m.y);
    if (uv.x > -r && uv.y > -r && uv.x < m.size * m.texel_m + r && uv.y < m.size * m.texel_m + r) near.push_back(p);
  }
  ASSERT_GT(near.size(), 200u);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> texelIndex(0, m.size - 1);
  double worst = 0.0, sum = 0.0, deepError = 0.0;
  int n = 0, columns = 0, deep = 0;
  for (int i = 0; i < 400; ++i) {
    const int x = texelIndex(rng), y = texelIndex(rng);
    const glm::vec4 texel = m.texels[size_t(y) * size_t(m.size) + size_t(x)];
    const glm::vec4 lower = m.texels[size_t(m.size + y) * size_t(m.size) + size_t(x)];
    if (texel.x == float(-sundepth::SUN_DEPTH_EMPTY)) continue;
    ++columns;
    const glm::dvec2 uv = texelCentre(m, x, y);
    const double total = bruteTau(near, m, toSun, uv, -1e6);
    EXPECT_NEAR(texel.w, total, kKnotTau * std::max(1.0, total)) << x << ", " << y;
    for (int k = 0; k < sundepth::SUN_DEPTH_KNOTS; ++k)
      if (total >= sundepth::sunDepthKnotTau(k)) {
        const double knot = sundepth::sunDepthKnot(glm::dvec4(texel), glm::dvec4(lower), k);
        EXPECT_NEAR(bruteTau(near, m, toSun, uv, knot), sundepth::sunDepthKnotTau(k), kKnotTau * std::max(1.0, sundepth::sunDepthKnotTau(k)))
            << x << ", " << y << " knot " << k;
      }
    for (int j = 0; j < 100; ++j) {
      const double sv = double(texel.x) + 200.0 - j * 60.0;
      const double exact = bruteTau(near, m, toSun, uv, sv), read = sundepth::sunDepthTau(glm::dvec4(texel), glm::dvec4(lower), sv);
      if (exact > 5.0 && exact < 100.0) {
        deepError += std::abs(read - exact) / exact;
        ++deep;
      }
      const double err = std::abs(std::exp(-read) - std::exp(-exact));
      worst = std::max(worst, err);
      // The mean over the points where the sunlight is partly through (above a column's top and
      // deep below it the error is trivially 0).
      if (exact > sundepth::SUN_DEPTH_TOP_TAU && exact < 5.0) {
        sum += err;
        ++n;
      }
    }
  }
  ASSERT_GT(columns, 100);
  ASSERT_GT(n, 1000);
  ASSERT_GT(deep, 1000);
  std::printf("sun depth map: %d columns, worst transmittance error %.4f, mean %.5f over the %d points with tau 0.05-5; "
              "depth 5-100 off by %.3f of itself on average (%d points)\n", columns, worst, sum / n, n, deepError / deep, deep);
  EXPECT_LT(worst, kTransmittanceError);
  EXPECT_LT(sum / n, kMeanTransmittanceError);
  EXPECT_LT(deepError / deep, kMeanDeepError);
}

namespace sundepthread {
// shaders/lib/sun_depth.glsl's reading at a point (as clouds/light.comp runs it at each particle's
// grid nodes) and the grid's interpolation, on a CPU map.
CUMULUS_SHADER_TYPES(double)
// One map (readMap), or the renderer's image of both (readImage, sunDepthImageTexels, readWidth
// texels wide).
const SunDepthMap* readMap = nullptr;
const std::vector<glm::vec4>* readImage = nullptr;
int readWidth = 0;
bool readOutside = false;  // a fetch outside the map (the shader's imageLoad would read 0)
Vec4 fetchSunDepth(IVec2 t) {
  const std::vector<glm::vec4>& texels = readImage ? *readImage : readMap->texels;
  const int width = readImage ? readWidth : readMap->size;
  const int rows = int(texels.size()) / width;
  if (t.x < 0 || t.y < 0 || t.x >= width || t.y >= rows) {
    readOutside = true;
    return Vec4(0.0);
  }
  return Vec4(texels[size_t(t.y) * size_t(width) + size_t(t.x)]);
}
#define SUN_DEPTH_HAS_MAP
#include "lib/hash.glsl"
#include "lib/silhouette.glsl"
#include "lib/sun_depth.glsl"
#undef SUN_DEPTH_HAS_MAP

// Map m's frame as level `level` of an image `width` texels wide (sunDepthMapFrame, as the shaders
// take CloudFrameParams' sunDepth and sunDepthFar).
SunDepthFrame frameOf(const SunDepthMap& m, glm::dvec3 toSun, int level, int width) {
  return sunDepthMapFrame(toSun, m.axisU, m.axisV, glm::dvec4(m.origin_m.x, m.origin_m.y, m.texel_m, double(m.size)), level, width);
}

SunDepthReading readWithOverlap(const SunDepthMap& m, glm::dvec3 toSun, const lut::gpu::CloudParticle& p, glm::dvec3 point) {
  readMap = &m;
  readImage = nullptr;
  return sunDepthReadAll(frameOf(m, toSun, 0, m.size), glm::dvec3(glm::vec3(p.centre_m)), glm::dvec3(glm::vec3(p.axisX)), glm::dvec3(glm::vec3(p.axisY)),
                         glm::dvec3(glm::vec3(p.axisZ)), glm::dvec3(p.axisX.w, p.axisY.w, p.axisZ.w), double(p.extra.y),
                         double(p.centre_m.w) * kMeanChordDensity, point);
}
glm::dvec4 readAll(const SunDepthMap& m, glm::dvec3 toSun, const lut::gpu::CloudParticle& p, glm::dvec3 point) {
  return readWithOverlap(m, toSun, p, point).light;
}
// The direct sunlight as the shading takes it: the map's, or the per-particle value beyond it.
double read(const SunDepthMap& m, glm::dvec3 toSun, const lut::gpu::CloudParticle& p, glm::dvec3 point, double perParticle) {
  return sunDepthLight(readAll(m, toSun, p, point), perParticle, 0.0, 0.0).x;
}

// The particle's grid of readings (clouds/common.glsl's writeSunGrid and sunGridRead, on the CPU): the raw readings'
// interpolation, which is what the shader's nodes hold where the map holds the point (nearer its edge they also mix
// in the walk's values, and they hold the overlap in w).
// The nodes go through a grid image laid out as the shader's (sunGridNodeTexel), the particle
// in the second row of squares, so that these tests also read the writer's layout with the reader's texels.
glm::dvec4 gridRead(const SunDepthMap& m, glm::dvec3 toSun, const lut::gpu::CloudParticle& p, glm::dvec3 point) {
  constexpr uint32_t kIndex = CLOUD_SUN_GRID_TILES_PER_ROW + 2;
  const glm::dvec3 c(glm::vec3(p.centre_m)), ax(glm::vec3(p.axisX)), ay(glm::vec3(p.axisY)), az(glm::vec3(p.axisZ));
  const glm::dvec3 radii(p.axisX.w, p.axisY.w, p.axisZ.w);
  const glm::ivec2 size = sunGridImageSize(kIndex + 1);
  std::vector<glm::dvec4> image(size_t(size.x) * size_t(size.y), glm::dvec4(-1.0));
  auto at = [&](glm::ivec2 t) -> glm::dvec4& { return image.at(size_t(t.y) * size_t(size.x) + size_t(t.x)); };
  for (int j = 0; j < CLOUD_SUN_GRID; ++j)
    for (int i = 0; i < CLOUD_SUN_GRID; ++i)
      at(sunGridNodeTexel(kIndex, i, j)) =
          readAll(m, toSun, p, sunGridNode(toSun, m.axisU, m.axisV, c, ax, ay, az, radii, double(p.extra.y), i, j));
  const glm::dvec2 g = sunGridCoordinates(point, c, m.axisU, m.axisV, sunGridExtent(m.axisU, m.axisV, ax, ay, az, radii));
  const glm::ivec2 cell = sunGridCell(g);
  // As the shader reads them: the cell's lower node, then its neighbouring texels.
  const glm::ivec2 t = sunGridNodeTexel(kIndex, cell.x, cell.y);
  return sunGridInterpolate(at(t), at(t + glm::ivec2(1, 0)), at(t + glm::ivec2(0, 1)), at(t + glm::ivec2(1, 1)), g);
}

// The renderer's two maps as the particle shaders read them (clouds/common.glsl's sunDepthRead):
// one image (`image`, sunDepthImageTexels), each map's frame from sunDepthMapFrame.
SunDepthReading readCascade(const std::vector<glm::vec4>& image, const SunDepthMap& nearMap, const SunDepthMap& farMap, glm::dvec3 toSun,
                            const lut::gpu::CloudParticle& p, glm::dvec3 point) {
  readImage = &image;
  readWidth = nearMap.size;
  return sunDepthReadCascade(frameOf(nearMap, toSun, 0, readWidth), frameOf(farMap, toSun, 1, readWidth), glm::dvec3(glm::vec3(p.centre_m)), glm::dvec3(glm::vec3(p.axisX)),
                             glm::dvec3(glm::vec3(p.axisY)), glm::dvec3(glm::vec3(p.axisZ)), glm::dvec3(p.axisX.w, p.axisY.w, p.axisZ.w),
                             double(p.extra.y), double(p.centre_m.w) * kMeanChordDensity, point);
}

// The cascade of two readings: the near one where it holds the point (its w = 1), the far one
// where the near one holds nothing, weighted by their holds in between, and nothing (w = 0) only
// where neither holds the point.
TEST(SunDepthMap, TheCascadeTakesTheNearMapWhereItHoldsThePoint) {
  SunDepthReading nearReading, farReading;
  nearReading.light = glm::dvec4(0.2, 3.0, 9.0, 1.0);
  nearReading.overlap = 1.5;
  farReading.light = glm::dvec4(0.6, 1.0, 4.0, 1.0);
  farReading.overlap = 0.5;
  SunDepthReading r = sunDepthCascade(nearReading, farReading);
  EXPECT_EQ(r.light, nearReading.light);
  EXPECT_EQ(r.overlap, nearReading.overlap);
  nearReading.light.w = 0.0;
  r = sunDepthCascade(nearReading, farReading);
  EXPECT_NEAR(glm::length(r.light - farReading.light), 0.0, 1e-15);
  EXPECT_NEAR(r.overlap, farReading.overlap, 1e-15);
  // Half held by the near map, the far one holding all: half each.
  nearReading.light.w = 0.5;
  r = sunDepthCascade(nearReading, farReading);
  EXPECT_NEAR(r.light.y, 2.0, 1e-12);
  EXPECT_NEAR(r.light.x, 0.4, 1e-12);
  EXPECT_NEAR(r.overlap, 1.0, 1e-12);
  EXPECT_NEAR(r.light.w, 1.0, 1e-12);
  // The far map fading out too: its share is what the near one leaves, times its own hold.
  farReading.light.w = 0.5;
  r = sunDepthCascade(nearReading, farReading);
  EXPECT_NEAR(r.light.w, 0.75, 1e-12);
  EXPECT_NEAR(r.light.y, (3.0 * 0.5 + 1.0 * 0.25) / 0.75, 1e-12);
  // Neither: w = 0, and sunDepthLight takes the particle's own light-occlusion values.
  nearReading.light = glm::dvec4(1.0, 0.0, 0.0, 0.0);
  farReading.light = glm::dvec4(1.0, 0.0, 0.0, 0.0);
  r = sunDepthCascade(nearReading, farReading);
  EXPECT_EQ(r.light.w, 0.0);
  EXPECT_EQ(sunDepthLight(r.light, 0.3, 7.0, 2.0), glm::dvec3(0.3, 7.0, 2.0));
}

// The renderer's two maps over an overcast layer: every particle within the cut-off is held by
// them at full weight, and at the point a camera below sees (the middle of a particle's flat
// base, just inside it), the other particles' optical depth towards the sun, as the shading takes
// it there (the reading past the particle's own chord plus the others inside that chord), follows
// the brute-force sum over the particles' chords. Beyond the near map the particles took the
// light-occlusion walk's depth from their centres instead (the only reading before the far map),
// which misses the neighbours beside a particle between its base and its centre's height.
TEST(SunDepthMap, TheFarMapCarriesTheDepthOutToTheCutoff) {
  using namespace sundepthtest;
  // Measured, of the depth: the near map's mean |error| 0.045 (its 64 m texels), the far map's
  // 0.20 (448 m texels: the bilinear reading between columns up to a particle apart), both
  // unbiased (+0.01, +0.04); the walk's from the centres is 0.41 too shallow on average.
  constexpr double kNearError = 0.1;
  constexpr double kFarError = 0.3;
  constexpr double kBias = 0.1;
  CloudSettings s = settings(0.9);
  const glm::dvec3 cam(0.0, 2.0, 0.0);
  std::vector<lut::gpu::CloudParticle> ps = buildParticles(s, cam);
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.75, -0.5));
  computeLightOcclusion(ps, toSun, 2.0 * s.quality.innerCellSize_m);
  const SunDepthMap nearMap = computeSunDepthMap(ps, toSun, cam, kSunDepthTexels, kSunDepthTexel_m);
  const SunDepthMap farMap = computeSunDepthMap(ps, toSun, cam, kSunDepthTexels, farSunDepthTexel_m(s.quality));
  EXPECT_EQ(farMap.texel_m, 448.0);
  const std::vector<glm::vec4> image = sunDepthImageTexels(&nearMap, &farMap);
  ASSERT_EQ(image.size(), size_t(4) * size_t(kSunDepthTexels) * size_t(kSunDepthTexels));
  double mapError[2] = {0.0, 0.0}, mapBias[2] = {0.0, 0.0}, walkError = 0.0;
  int counted[2] = {0, 0}, held = 0;
  for (size_t i = 0; i < ps.size(); i += 7) {
    const auto& p = ps[i];
    const glm::dvec3 c(glm::vec3(p.centre_m)), up(glm::vec3(p.axisY));
    const double distance = glm::length(glm::dvec2(c.x, c.z));
    if (distance > s.quality.cutoffDistance_m) continue;
    const SunDepthReading r = readCascade(image, nearMap, farMap, toSun, p, c);
    EXPECT_EQ(r.light.w, 1.0) << "particle " << i << " at " << distance << " m";
    held += r.light.w == 1.0;
    // Just above the flat base's middle, and the others' chords from there towards the sun.
    const glm::dvec3 point = c + up * (double(p.axisY.w) * (double(p.extra.y) + 0.02));
    std::vector<lut::gpu::CloudParticle> others;
    for (size_t j = 0; j < ps.size(); ++j)
      if (j != i && glm::length(glm::dvec3(glm::vec3(ps[j].centre_m)) - c) < 20000.0) others.push_back(ps[j]);
    const double exact = bruteTau(others, nearMap, toSun, {glm::dot(point, nearMap.axisU), glm::dot(point, nearMap.axisV)},
                                  glm::dot(point, toSun));
    if (exact < 5.0) continue;  // the diffusion's depths: a thin column's light is the direct beam's
    const SunDepthReading at = readCascade(image, nearMap, farMap, toSun, p, point);
    const double shaded = at.light.y + at.overlap;
    const int region = nearMap.texel_m * nearMap.size * 0.4 > std::max(std::abs(glm::dot(c, nearMap.axisU)), std::abs(glm::dot(c, nearMap.axisV))) ? 0 : 1;
    mapError[region] += std::abs(shaded - exact) / exact;
    mapBias[region] += (shaded - exact) / exact;
    ++counted[region];
    if (region == 1) walkError += (double(p.extra.z) - exact) / exact;
  }
  ASSERT_GT(counted[0], 30);
  ASSERT_GT(counted[1], 300);
  std::printf("%d particles held; the others' depth towards the sun from a particle's base, off by (of itself, mean |error|, "
              "mean error): the maps %.3f, %+.3f inside the near map (%d particles), %.3f, %+.3f beyond it (%d); there the walk's "
              "from the centre %+.3f\n",
              held, mapError[0] / counted[0], mapBias[0] / counted[0], counted[0], mapError[1] / counted[1], mapBias[1] / counted[1],
              counted[1], walkError / counted[1]);
  EXPECT_LT(mapError[0] / counted[0], kNearError);
  EXPECT_LT(mapError[1] / counted[1], kFarError);
  EXPECT_LT(std::abs(mapBias[0] / counted[0]), kBias);
  EXPECT_LT(std::abs(mapBias[1] / counted[1]), kBias);
  readImage = nullptr;
}

// Every grid node of every particle (where clouds/light.comp reads the maps) is held by the near
// map or the far one at full weight, at each preset, for a high and a low sun and a camera on
// the ground and in the layer, and no reading falls outside the image: the far map's texel
// (farSunDepthTexel_m) is sized from the cut-off and the largest particle, not from a rounding
// that happens to leave room. The fourth case, normal with a cut-off of 32 768 m, is one where
// 2.5 cut-offs are a whole number of 64 m texels: a map sized that way (the first rule) left
// grid nodes at w 0.971 there.
TEST(SunDepthMap, EveryParticleIsHeldByTheMapsAtEveryPreset) {
  for (const char* preset : {"draft", "normal", "high", "normal, 32768 m"}) {
    CloudSettings s = settings(0.6);
    const Result<Quality> q = qualityPreset(std::string(preset).substr(0, std::string(preset).find(',')));
    ASSERT_TRUE(q.ok()) << preset;
    s.quality = q.value();
    if (std::string(preset).find(',') != std::string::npos) s.quality.cutoffDistance_m = 32768.0;
    for (const glm::dvec3 cam : {glm::dvec3(0.0, 2.0, 0.0), glm::dvec3(1234.0, 1800.0, -567.0)})
      for (const glm::dvec3 toSun : {glm::normalize(glm::dvec3(0.3, 1.7, -0.5)), glm::normalize(glm::dvec3(0.6, 0.09, 0.8))}) {
        const std::vector<lut::gpu::CloudParticle> ps = buildParticles(s, cam);
        const SunDepthMap nearMap = computeSunDepthMap(ps, toSun, cam, kSunDepthTexels, kSunDepthTexel_m);
        const SunDepthMap farMap = computeSunDepthMap(ps, toSun, cam, kSunDepthTexels, farSunDepthTexel_m(s.quality));
        const std::vector<glm::vec4> image = sunDepthImageTexels(&nearMap, &farMap);
        readOutside = false;
        double least = 1.0;
        int nodes = 0;
        for (const auto& p : ps) {
          const glm::dvec3 c(glm::vec3(p.centre_m)), ax(glm::vec3(p.axisX)), ay(glm::vec3(p.axisY)), az(glm::vec3(p.axisZ));
          const glm::dvec3 radii(p.axisX.w, p.axisY.w, p.axisZ.w);
          for (int j = 0; j < CLOUD_SUN_GRID; ++j)
            for (int i = 0; i < CLOUD_SUN_GRID; ++i) {
              const glm::dvec3 node = sunGridNode(toSun, nearMap.axisU, nearMap.axisV, c, ax, ay, az, radii, double(p.extra.y), i, j);
              least = std::min(least, readCascade(image, nearMap, farMap, toSun, p, node).light.w);
              ++nodes;
            }
        }
        EXPECT_EQ(least, 1.0) << preset << ", far texels " << farMap.texel_m << " m, " << nodes << " nodes";
        EXPECT_FALSE(readOutside) << preset;
      }
  }
  readImage = nullptr;
}

TEST(SunDepthMap, TheGridImageHoldsEachParticlesNodesOnce) {
  // Every node of every particle has its own texel inside the image, each particle's nodes are a
  // square of their own, and a cell's four nodes are its neighbouring texels along u and v (the
  // shader reads them so). Across the first row of squares and into the second.
  constexpr uint32_t kParticles = CLOUD_SUN_GRID_TILES_PER_ROW + 3;
  const glm::ivec2 size = sunGridImageSize(kParticles);
  EXPECT_EQ(size, glm::ivec2(CLOUD_SUN_GRID_TILES_PER_ROW * CLOUD_SUN_GRID, 2 * CLOUD_SUN_GRID));
  EXPECT_EQ(sunGridImageSize(0), glm::ivec2(CLOUD_SUN_GRID_TILES_PER_ROW * CLOUD_SUN_GRID, CLOUD_SUN_GRID));
  std::vector<int> owner(size_t(size.x) * size_t(size.y), -1);
  for (uint32_t particle = 0; particle < kParticles; ++particle) {
    const glm::ivec2 first = sunGridNodeTexel(particle, 0, 0);
    for (int j = 0; j < CLOUD_SUN_GRID; ++j)
      for (int i = 0; i < CLOUD_SUN_GRID; ++i) {
        const glm::ivec2 t = sunGridNodeTexel(particle, i, j);
        ASSERT_TRUE(t.x >= 0 && t.y >= 0 && t.x < size.x && t.y < size.y) << particle << " " << i << " " << j;
        EXPECT_EQ(t, first + glm::ivec2(i, j));
        int& o = owner[size_t(t.y) * size_t(size.x) + size_t(t.x)];
        EXPECT_EQ(o, -1) << "texel " << t.x << ", " << t.y << " is taken twice";
        o = int(particle);
      }
  }
  for (double gu : {0.0, 0.4, double(CLOUD_SUN_GRID - 1)})
    for (double gv : {0.0, 1.7, double(CLOUD_SUN_GRID - 1)}) {
      const glm::ivec2 cell = sunGridCell(glm::dvec2(gu, gv));
      for (uint32_t particle : {1u, uint32_t(CLOUD_SUN_GRID_TILES_PER_ROW - 1), uint32_t(CLOUD_SUN_GRID_TILES_PER_ROW)}) {
        const glm::ivec2 t = sunGridNodeTexel(particle, cell.x, cell.y);
        EXPECT_EQ(sunGridNodeTexel(particle, cell.x + 1, cell.y), t + glm::ivec2(1, 0));
        EXPECT_EQ(sunGridNodeTexel(particle, cell.x, cell.y + 1), t + glm::ivec2(0, 1));
        EXPECT_EQ(sunGridNodeTexel(particle, cell.x + 1, cell.y + 1), t + glm::ivec2(1, 1));
      }
    }
}

// A point of p's cut solid from unit-sphere coordinates.
glm::dvec3 pointOf(const lut::gpu::CloudParticle& p, glm::dvec3 unit) {
  return glm::dvec3(glm::vec3(p.centre_m)) + glm::dvec3(glm::vec3(p.axisX)) * (unit.x * p.axisX.w) +
         glm::dvec3(glm::vec3(p.axisY)) * (unit.y * p.axisY.w) + glm::dvec3(glm::vec3(p.axisZ)) * (unit.z * p.axisZ.w);
}

lut::gpu::CloudParticle tiltedParticle(glm::vec3 centre, float sigma, float cut) {
  lut::gpu::CloudParticle p{};
  const glm::dvec3 ax = glm::normalize(glm::dvec3(1.0, 0.0, 0.3)), ay(0.0, 1.0, 0.0), az = glm::cross(ax, ay);
  p.centre_m = glm::vec4(centre, sigma);
  p.axisX = glm::vec4(glm::vec3(ax), 500.0f);
  p.axisY = glm::vec4(glm::vec3(ay), 300.0f);
  p.axisZ = glm::vec4(glm::vec3(az), 350.0f);
  p.extra = glm::vec4(0.0f, cut, 0.0f, 0.0f);
  return p;
}
}  // namespace sundepthread

// The map holds each particle's own depth too; read at any of its points, a particle alone lets all the
// sunlight through at every point of it (its own shadow is in its LUTs), on either side of the
// texels' rays, also at its flat base, and the other particles' depth towards the sun and their
// whole column are 0. A reading that subtracted nothing would give e^-20 in its middle.
TEST(SunDepthMap, APixelIsNotShadowedByItsOwnParticle) {
  using namespace sundepthread;
  const lut::gpu::CloudParticle p = tiltedParticle({300.0f, 1800.0f, -2000.0f}, 0.06f, -0.4f);
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.4, 0.5, -0.7));
  const SunDepthMap m = computeSunDepthMap({p}, toSun, {0.0, 2.0, 0.0}, 128, 64.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  readOutside = false;
  int n = 0;
  for (int i = 0; i < 4000; ++i) {
    const glm::dvec3 unit(u(rng), u(rng), u(rng));
    if (glm::dot(unit, unit) > 1.0 || unit.y < -0.4) continue;
    const glm::dvec4 r = readAll(m, toSun, p, pointOf(p, unit));
    EXPECT_NEAR(r.x, 1.0, 1e-9) << unit.x << ", " << unit.y << ", " << unit.z;
    EXPECT_NEAR(r.y, 0.0, 1e-9);
    EXPECT_NEAR(r.z, 0.0, 1e-4);  // the whole depth stored in float: ~1e-6 of a depth of 20
    EXPECT_EQ(r.w, 1.0);
    ++n;
  }
  EXPECT_GT(n, 1500);
  EXPECT_FALSE(readOutside);
}

// The particle's grid of readings: every node sits where the sun's ray through it leaves the
// particle (on its sphere or its flat base, with nothing of it further towards the sun), and a
// point's grid coordinates at a node are the node's indices (for a node pulled inwards because
// its ray would have missed the particle, on the way from the middle towards them), so the
// shading's interpolation meets each node's reading there.
TEST(SunDepthMap, AParticlesGridNodesLieWhereTheSunLeavesIt) {
  using namespace sundepthread;
  const lut::gpu::CloudParticle p = tiltedParticle({300.0f, 1800.0f, -2000.0f}, 0.06f, -0.4f);
  const glm::dvec3 c(glm::vec3(p.centre_m)), ax(glm::vec3(p.axisX)), ay(glm::vec3(p.axisY)), az(glm::vec3(p.axisZ));
  const glm::dvec3 radii(p.axisX.w, p.axisY.w, p.axisZ.w);
  for (const glm::dvec3 toSun : {glm::normalize(glm::dvec3(0.4, 0.5, -0.7)), glm::dvec3(0.0, 1.0, 0.0), glm::normalize(glm::dvec3(-0.9, 0.1, 0.2))}) {
    glm::dvec3 u, v;
    lightSpaceAxes(toSun, &u, &v);
    const glm::dvec2 extent = sunGridExtent(u, v, ax, ay, az, radii);
    int hits = 0, inPlace = 0;
    for (int j = 0; j < CLOUD_SUN_GRID; ++j)
      for (int i = 0; i < CLOUD_SUN_GRID; ++i) {
        const glm::dvec3 node = sunGridNode(toSun, u, v, c, ax, ay, az, radii, double(p.extra.y), i, j);
        const glm::dvec2 g = sunGridCoordinates(node, c, u, v, extent);
        const glm::dvec2 middle(0.5 * (CLOUD_SUN_GRID - 1)), toNode = glm::dvec2(i, j) - middle, toG = g - middle;
        EXPECT_NEAR(toNode.x * toG.y - toNode.y * toG.x, 0.0, 1e-9) << i << ", " << j;
        const double along = glm::dot(toG, toNode) / glm::dot(toNode, toNode);
        EXPECT_GT(along, 0.0);
        EXPECT_LE(along, 1.0 + 1e-9);
        if (along > 1.0 - 1e-9) ++inPlace;
        const glm::dvec3 q = sundepthtest::toParticleUnits(p, node - c), dq = sundepthtest::toParticleUnits(p, toSun);
        const CutSphereChord above = cutSphereChord(q + dq * 1e-3, dq, double(p.extra.y));
        const bool inside = glm::dot(q, q) <= 1.0 + 1e-9 && q.y >= double(p.extra.y) - 1e-9;
        EXPECT_TRUE(inside) << "node " << i << ", " << j << " off the particle";
        if (!inside) continue;
        ++hits;
        EXPECT_TRUE(std::abs(glm::length(q) - 1.0) < 1e-9 || std::abs(q.y - double(p.extra.y)) < 1e-9) << i << ", " << j;
        EXPECT_FALSE(above.rho2 < 1.0 && above.t1 > std::max(above.t0, 0.0)) << "more of the particle towards the sun at " << i << ", " << j;
      }
    EXPECT_EQ(hits, CLOUD_SUN_GRID * CLOUD_SUN_GRID);
    EXPECT_GE(inPlace, 4);  // the middle nodes at least
  }
}

// A large particle between another and the sun, 200 m of clear air above it, shadows the second
// one's points by the optical depth of its chord above each of them: at the points where the
// shading reads the map (where the sun's ray from a point of the particle leaves it), read within
// kWorst of exp(-exact), and within kMean on average, with the column ending at the particle and
// with a third particle below it. Measured: worst 0.0007 and 0.0011, mean 0.0003 and 0.0002;
// 0.052 and 0.031 in both without sunDepthBoundAbove, where the linear reading spans the clear air
// and reads the particle's top as deep as the knot inside it. Outside the map, and over its outer tenth in
// part, the particle's own occlusion value is returned.
TEST(SunDepthMap, AnotherParticleShadowsAPixelByItsChord) {
  using namespace sundepthread;
  constexpr double kWorst = 0.005, kMean = 0.002;
  // The particle's grid of readings, which the shading interpolates, against the exact value:
  // its nodes are ~230 m apart here, across an occluder whose chord changes over ~900 m (0.0145).
  constexpr double kGridWorst = 0.025;
  // Of the whole column: four texels' readings of a chord that is concave across them, h^2/8 |chord''|
  // with h = 64 m: 0.6 % through the middle of a particle of radius 300 m, ~2 % at 0.7 of it.
  constexpr double kColumn = 0.03;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.8, -0.2));
  const lut::gpu::CloudParticle own = tiltedParticle({0.0f, 1600.0f, -1000.0f}, 0.05f, -0.4f);
  lut::gpu::CloudParticle occluder{};
  const glm::dvec3 above = glm::dvec3(0.0, 1600.0, -1000.0) + toSun * 1400.0;
  occluder.centre_m = glm::vec4(glm::vec3(above), 0.004f);
  occluder.axisX = glm::vec4(1.0f, 0.0f, 0.0f, 900.0f);
  occluder.axisY = glm::vec4(0.0f, 1.0f, 0.0f, 700.0f);
  occluder.axisZ = glm::vec4(0.0f, 0.0f, 1.0f, 900.0f);
  occluder.extra = glm::vec4(0.0f, -1.0f, 0.0f, 0.0f);
  lut::gpu::CloudParticle below = tiltedParticle(glm::vec3(glm::dvec3(0.0, 1600.0, -1000.0) - toSun * 500.0), 0.03f, -1.0f);
  for (const bool withBelow : {false, true}) {
    std::vector<lut::gpu::CloudParticle> ps = {occluder, own};
    if (withBelow) ps.push_back(below);
    const SunDepthMap m = computeSunDepthMap(ps, toSun, {0.0, 2.0, 0.0}, 128, 64.0);
    std::mt19937 rng(12);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    readOutside = false;
    double worst = 0.0, darkest = 1.0, sum = 0.0;
    int n = 0, columnsChecked = 0;
    double gridWorst = 0.0;
    for (int i = 0; i < 3000; ++i) {
      const glm::dvec3 unit(u(rng), u(rng), u(rng));
      if (glm::dot(unit, unit) > 1.0 || unit.y < -0.4) continue;
      // Where the sun's ray from there leaves the particle (the sun is above: through the sphere).
      const glm::dvec3 sunUnit(glm::dot(toSun, glm::dvec3(glm::vec3(own.axisX))) / own.axisX.w,
                               glm::dot(toSun, glm::dvec3(glm::vec3(own.axisY))) / own.axisY.w,
                               glm::dot(toSun, glm::dvec3(glm::vec3(own.axisZ))) / own.axisZ.w);
      const glm::dvec3 point = pointOf(own, unit) + toSun * ref::distancesToUnitSphere(unit, sunUnit).x;
      // The occluder's chord above the point (its unit sphere, uncut).
      const glm::dvec3 c(glm::vec3(occluder.centre_m));
      const glm::dvec3 scale(1.0 / 900.0, 1.0 / 700.0, 1.0 / 900.0);
      const glm::dvec3 q = (point - c) * scale, dq = toSun * scale;
      const double a = glm::dot(dq, dq), b = glm::dot(q, dq), cc = glm::dot(q, q) - 1.0, disc = b * b - a * cc;
      // Away from the occluder's outline only, where the chord is smooth across a texel.
      if (disc <= 0.0 || std::sqrt(disc) / a < 300.0) continue;
      const double chord = std::max((-b + std::sqrt(disc)) / a - std::max((-b - std::sqrt(disc)) / a, 0.0), 0.0);
      const double exact = std::exp(-0.004 * kMeanChordDensity * chord), got = read(m, toSun, own, point, -1.0);
      // The others' whole column through the point: the occluder's full chord (and the one below's).
      const double wholeOccluder = 0.004 * kMeanChordDensity * 2.0 * std::sqrt(disc) / a;
      const glm::dvec4 r = readAll(m, toSun, own, point);
      // The particle below lies wholly below the point along the sun: in the whole column, not
      // in the depth towards the sun.
      double wholeBelow = 0.0;
      bool nearBelowsOutline = false;
      if (withBelow) {
        const glm::dvec3 bq = sundepthtest::toParticleUnits(below, point - glm::dvec3(glm::vec3(below.centre_m)));
        const glm::dvec3 bd = sundepthtest::toParticleUnits(below, toSun);
        const double ba = glm::dot(bd, bd), bb = glm::dot(bq, bd), bdisc = bb * bb - ba * (glm::dot(bq, bq) - 1.0);
        // Its chord falls to 0 like a square root at its outline, which four texels' readings
        // cannot follow: only rays well inside it or well clear of it (closest approach under
        // 0.7 or over 1.3 of its radius) are checked.
        const glm::dvec3 closest = bq - bd * (bb / ba);
        nearBelowsOutline = std::abs(glm::length(closest) - 1.0) < 0.3;
        if (bdisc > 0.0) {
          ASSERT_LT((-bb + std::sqrt(bdisc)) / ba, 0.0) << "the particle below reaches above the point";
          wholeBelow = 0.03 * kMeanChordDensity * 2.0 * std::sqrt(bdisc) / ba;
        }
      }
      if (!nearBelowsOutline) {
        EXPECT_NEAR(r.z, wholeOccluder + wholeBelow, kColumn * (wholeOccluder + wholeBelow));
        EXPECT_NEAR(r.z - r.y, wholeBelow, kColumn * (wholeOccluder + wholeBelow));
        ++columnsChecked;
      }
      EXPECT_NEAR(r.y, -std::log(exact), kColumn * wholeOccluder);
      worst = std::max(worst, std::abs(got - exact));
      sum += std::abs(got - exact);
      ++n;
      // What the shading takes: the particle's grid of readings (nodes ~1/3 of its width apart).
      const double fromGrid = sunDepthLight(gridRead(m, toSun, own, point), -1.0, 0.0, 0.0).x;
      gridWorst = std::max(gridWorst, std::abs(fromGrid - exact));
      darkest = std::min(darkest, exact);
    }
    ASSERT_GT(n, 300);
    EXPECT_GT(columnsChecked, 200);
    std::printf("under the occluder%s: worst |read - exact| %.4f, mean %.4f over %d points, darkest exact %.3f; from the grid worst %.4f\n",
                withBelow ? ", a particle below" : "", worst, sum / n, n, darkest, gridWorst);
    EXPECT_LT(gridWorst, kGridWorst);
    EXPECT_LT(worst, kWorst) << withBelow;
    EXPECT_LT(sum / n, kMean) << withBelow;
    EXPECT_LT(darkest, 0.3);  // the occluder really shadows
    EXPECT_FALSE(readOutside);
    // Off the map: the per-particle value.
    const glm::dvec3 far = m.origin_m.x * m.axisU + m.origin_m.y * m.axisV - 500.0 * m.axisU;
    EXPECT_EQ(read(m, toSun, own, far, 0.25), 0.25);
  }
}

// The other particles inside a particle's own chord along the sun (sunDepthReadAll's overlap):
// at each of its grid nodes (where the shading reads it), a second particle overlapping its
// sunward half is read as its extinction x the length of its chord inside the first's, within
// kOverlap of the larger of that and 1 (the knots' linear reading across the chords' ends, and
// the map's 32 m texels). A particle alone, or under a particle clear of it, overlaps nothing.
// Measured: worst 0.16 of the depth (read 4.0 for 4.8), over the 4 nodes where the second
// particle's chord inside is deeper than 1; 0.12 where the exact is 0 (a texel beside the node's
// ray crosses the second particle).
TEST(SunDepthMap, OverlapCountsTheOthersInsideAParticlesChord) {
  using namespace sundepthread;
  constexpr double kOverlap = 0.2;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.8, -0.2));
  const lut::gpu::CloudParticle own = tiltedParticle({0.0f, 1600.0f, -1000.0f}, 0.05f, -0.4f);
  lut::gpu::CloudParticle other = tiltedParticle(glm::vec3(glm::dvec3(0.0, 1600.0, -1000.0) + toSun * 250.0), 0.04f, -1.0f);
  other.axisX.w = other.axisY.w = other.axisZ.w = 280.0f;
  lut::gpu::CloudParticle clear = other;
  clear.centre_m = glm::vec4(glm::vec3(glm::dvec3(0.0, 1600.0, -1000.0) + toSun * 1500.0), 0.04f);
  const glm::dvec3 c(glm::vec3(own.centre_m)), ax(glm::vec3(own.axisX)), ay(glm::vec3(own.axisY)), az(glm::vec3(own.axisZ));
  const glm::dvec3 radii(own.axisX.w, own.axisY.w, own.axisZ.w);
  // The exact overlap along the sun ray through `node` (where it leaves `own`): other's chord
  // inside own's.
  auto chordOf = [&](const lut::gpu::CloudParticle& p, glm::dvec3 origin, double& t0, double& t1) {
    const glm::dvec3 pc(glm::vec3(p.centre_m)), px(glm::vec3(p.axisX)), py(glm::vec3(p.axisY)), pz(glm::vec3(p.axisZ));
    const glm::dvec3 inv(1.0 / p.axisX.w, 1.0 / p.axisY.w, 1.0 / p.axisZ.w);
    const CutSphereChord k = cutSphereChord(sunDepthAlongAxes(origin - pc, px, py, pz, inv), sunDepthAlongAxes(toSun, px, py, pz, inv),
                                            double(p.extra.y));
    t0 = k.t0;
    t1 = k.t1;
    return k.rho2 < 1.0 && !k.levelBelow && k.t1 > k.t0;
  };
  int overlapping = 0;
  double worst = 0.0;
  for (const int setup : {0, 1, 2}) {
    std::vector<lut::gpu::CloudParticle> ps = {own};
    if (setup == 1) ps.push_back(other);
    if (setup == 2) ps.push_back(clear);
    const SunDepthMap m = computeSunDepthMap(ps, toSun, {0.0, 2.0, 0.0}, 256, 32.0);
    readOutside = false;
    for (int j = 0; j < CLOUD_SUN_GRID; ++j)
      for (int i = 0; i < CLOUD_SUN_GRID; ++i) {
        const glm::dvec3 node = sunGridNode(toSun, m.axisU, m.axisV, c, ax, ay, az, radii, double(own.extra.y), i, j);
        double exact = 0.0, a0, a1, b0, b1;
        if (setup == 1 && chordOf(own, node, a0, a1) && chordOf(other, node, b0, b1))
          exact = double(other.centre_m.w) * kMeanChordDensity * std::max(std::min(a1, b1) - std::max(a0, b0), 0.0);
        const double read = readWithOverlap(m, toSun, own, node).overlap;
        if (exact > 1.0) ++overlapping;
        worst = std::max(worst, std::abs(read - exact) / std::max(exact, 1.0));
        EXPECT_NEAR(read, exact, kOverlap * std::max(exact, 1.0)) << "setup " << setup << " node " << i << ", " << j;
      }
    EXPECT_FALSE(readOutside);
  }
  std::printf("overlap: %d nodes overlapped, worst error %.3f of the depth\n", overlapping, worst);
  EXPECT_GE(overlapping, 4);
}

// A grid node's value (sunGridNodeValue, what clouds/light.comp stores per node) and the light a
// pixel takes from it (sunGridNodeLight): inside the map the reading's own light, its overlap's
// share shading the direct light and moving from the depth away from the sun to the depth
// towards it, within the whole column; beyond the map the particle's own light-occlusion values,
// which the overlap does not touch; between, the mix.
TEST(SunDepthMap, AGridNodeHoldsTheLightTheShadingTakes) {
  using namespace sundepthread;
  const double T = 0.4, toward = 3.0, whole = 10.0, overlap = 2.0;
  const double ppDirect = 0.9, ppToward = 0.1, ppAway = 5.0;
  // Inside the map.
  const glm::dvec4 inside = sunGridNodeValue(glm::dvec4(T, toward, whole, 1.0), overlap, ppDirect, ppToward, ppAway);
  EXPECT_NEAR(inside.x, T, 1e-12);
  EXPECT_NEAR(inside.y, toward, 1e-12);
  EXPECT_NEAR(inside.z, whole, 1e-12);
  EXPECT_NEAR(inside.w, overlap, 1e-12);
  for (double share : {0.0, 0.3, 1.0}) {
    const glm::dvec3 l = sunGridNodeLight(inside, share);
    EXPECT_NEAR(l.x, T * std::exp(-overlap * share), 1e-12) << share;
    EXPECT_NEAR(l.y, toward + overlap * share, 1e-12) << share;
    EXPECT_NEAR(l.y + l.z, whole, 1e-12) << share;  // the depth moves from away to towards
  }
  // Towards the sun never deeper than the whole column.
  const glm::dvec3 deep = sunGridNodeLight(sunGridNodeValue(glm::dvec4(T, 9.5, whole, 1.0), overlap, ppDirect, ppToward, ppAway), 1.0);
  EXPECT_NEAR(deep.y, whole, 1e-12);
  EXPECT_NEAR(deep.z, 0.0, 1e-12);
  // Beyond the map: the particle's own values, whatever the reading and its share.
  const glm::dvec3 beyond = sunGridNodeLight(sunGridNodeValue(glm::dvec4(T, toward, whole, 0.0), overlap, ppDirect, ppToward, ppAway), 1.0);
  EXPECT_NEAR(beyond.x, ppDirect, 1e-12);
  EXPECT_NEAR(beyond.y, ppToward, 1e-12);
  EXPECT_NEAR(beyond.z, ppAway, 1e-12);
  // Half way: the mix, and half the overlap.
  const glm::dvec4 half = sunGridNodeValue(glm::dvec4(T, toward, whole, 0.5), overlap, ppDirect, ppToward, ppAway);
  EXPECT_NEAR(half.x, 0.5 * (T + ppDirect), 1e-12);
  EXPECT_NEAR(half.z, 0.5 * (whole + ppToward + ppAway), 1e-12);
  EXPECT_NEAR(half.w, 0.5 * overlap, 1e-12);
}

// The same chords in any order give the same bytes (the map's bands and the particles' order
// must not show in the render).
TEST(SunDepthMap, KnotsDoNotDependOnTheChordsOrder) {
  std::vector<SunChord> chords = {{100.0, 400.0, 0.02}, {250.0, 900.0, 0.05}, {-300.0, 120.0, 0.01}, {250.0, 400.0, 0.03}, {950.0, 1000.0, 0.2}};
  const SunDepthTexel first = sunDepthKnots(chords);
  std::mt19937 rng(5);
  for (int i = 0; i < 20; ++i) {
    std::shuffle(chords.begin(), chords.end(), rng);
    const SunDepthTexel again = sunDepthKnots(chords);
    EXPECT_EQ(std::memcmp(&first, &again, sizeof first), 0);
  }
  // Above the top nothing, then 0.2 per m from 1000 m down: tau 0.05 at 999.75 m, 1 at 995 m, 3
  // at 985 m, 8 at 960 m, 10 at 950 m; clear to 900 m, then 0.05 per m: 20 at 700 m, 35 at 400 m;
  // 0.1 per m: 50 at 250 m. The whole depth is 0.02 x 300 + 0.05 x 650 + 0.01 x 420 + 0.03 x 150 +
  // 0.2 x 50 = 57.2, the bottom at -300 m.
  const double knots[] = {999.75, 995.0, 985.0, 960.0, 700.0, 250.0};
  for (int k = 0; k < sundepth::SUN_DEPTH_KNOTS; ++k)
    EXPECT_NEAR(sundepth::sunDepthKnot(glm::dvec4(first.upper), glm::dvec4(first.lower), k), knots[k], 1e-3) << "knot " << k;
  EXPECT_NEAR(first.upper.w, 57.2, 1e-4);
  EXPECT_NEAR(first.lower.w, -300.0, 1e-4);
  // Read: exact between knots with no chord ending between (970 m: 6), the whole depth at the
  // bottom and below it, and growing on the way (linear between knots across the clear gap and
  // the chords' ends, not exact there).
  EXPECT_NEAR(sundepth::sunDepthTau(glm::dvec4(first.upper), glm::dvec4(first.lower), 970.0), 6.0, 1e-3);
  double previous = 0.0;
  for (double sv = 1100.0; sv > -400.0; sv -= 10.0) {
    const double tau = sundepth::sunDepthTau(glm::dvec4(first.upper), glm::dvec4(first.lower), sv);
    EXPECT_GE(tau, previous) << sv;
    previous = tau;
  }
  EXPECT_NEAR(sundepth::sunDepthTau(glm::dvec4(first.upper), glm::dvec4(first.lower), -300.0), 57.2, 1e-3);
  EXPECT_NEAR(sundepth::sunDepthTau(glm::dvec4(first.upper), glm::dvec4(first.lower), -1000.0), 57.2, 1e-3);
}

namespace proxy {
using glm::dvec2;
using glm::dvec3;
double cross2(dvec2 a, dvec2 b) { return a.x * b.y - a.y * b.x; }
}  // namespace proxy

TEST(ProxyGeometry, NearProxyIsItsRectangleWoundAsABackFace) {
  // Near or inside a particle the fan draws a clip-space rectangle (lib/particle.glsl,
  // nearProxyClip): its first two triangles tile the rectangle, the other two are empty, and
  // every triangle is wound as the polygon's are: clockwise in Vulkan's framebuffer (y down), a
  // negative area a = -1/2 sum(x_i y_i+1 - x_i+1 y_i), which is a back face for the pipeline's
  // counter-clockwise front faces, so culling the front faces keeps it.
  using namespace proxy;
  namespace P = lut::ref;
  const dvec2 lo(-0.3, -1.01), hi(0.8, 0.4);
  double area = 0.0;
  for (int t = 0; t < PROXY_POLYGON_TRIANGLES; ++t) {
    dvec2 v[3];
    for (int k = 0; k < 3; ++k) v[k] = P::nearProxyClip(lo, hi, 3 * t + k);
    for (const dvec2& c : v) {
      EXPECT_TRUE((c.x == lo.x || c.x == hi.x) && (c.y == lo.y || c.y == hi.y)) << "triangle " << t << " leaves the rectangle's corners";
    }
    double a = 0.0;
    for (int k = 0; k < 3; ++k) a -= 0.5 * cross2(v[k], v[(k + 1) % 3]);
    if (t < 2) {
      EXPECT_LT(a, 0.0) << "triangle " << t << " is a front face, which culling removes";
    } else {
      EXPECT_EQ(a, 0.0) << "triangle " << t << " should be empty";
    }
    area += std::abs(a);
  }
  EXPECT_NEAR(area, (hi.x - lo.x) * (hi.y - lo.y), 1e-12) << "the two triangles must tile the rectangle";
}

TEST(ProxyGeometry, SilhouettePolygonCoversTheEllipsoidTightly) {
  // The polygon the rasterizer draws for a particle seen from outside must contain the
  // ellipsoid's whole projection (else pixels of the particle are lost) and should not be much
  // larger (every covered pixel is shaded). Random ellipsoids, camera at the origin.
  using namespace proxy;
  namespace P = lut::ref;
  // A hexagon around a circle covers 6 tan(pi / 6) / pi = 1.103 x its area. Perspective
  // enlarges the polygon's near corners more than the ellipse: an elongated particle 2.6 radii
  // away measured 1.534, the mean over all trials 1.107 (what the pass pays).
  constexpr double kMaxAreaRatio = 1.6;
  constexpr double kMaxMeanAreaRatio = 1.12;
  // Silhouette samples may touch the polygon's sides (tangency): allowed 1e-9 of the extent.
  constexpr double kInsideEpsilon = 1e-9;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto unitVector = [&] {
    const double z = 2.0 * u01(rng) - 1.0, phi = 2.0 * P::PARTICLE_PI * u01(rng), s = std::sqrt(1.0 - z * z);
    return dvec3(s * std::cos(phi), z, s * std::sin(phi));
  };
  double worstRatio = 0.0, sumRatio = 0.0;
  int polygons = 0, nearOnes = 0, wide = 0, totalOutside = 0, firstBad = -1;
  for (int trial = 0; trial < 300; ++trial) {
    const dvec3 a0 = unitVector();
    const dvec3 a1 = glm::normalize(glm::cross(a0, unitVector()));
    const dvec3 a2 = glm::cross(a0, a1);
    const dvec3 radii(100.0 + 400.0 * u01(rng), 50.0 + 300.0 * u01(rng), 100.0 + 400.0 * u01(rng));
    const dvec3 ax = a0 * radii.x, ay = a1 * radii.y, az = a2 * radii.z;
    // Centres from inside the particle out to 60 radii.
    const double distance = (0.3 + 60.0 * u01(rng) * u01(rng)) * std::max({radii.x, radii.y, radii.z});
    const dvec3 centre = unitVector() * distance;
    const dvec3 e(glm::dot(-centre, a0) / radii.x, glm::dot(-centre, a1) / radii.y, glm::dot(-centre, a2) / radii.z);
    const glm::dvec4 first = P::silhouettePolygonVertex(centre, ax, ay, az, 0);
    if (glm::length(e) < P::PROXY_MIN_DISTANCE) {
      EXPECT_EQ(first.w, 0.0) << "near or inside: the near rectangle is drawn";
      ++nearOnes;
      continue;
    }
    ASSERT_EQ(first.w, 1.0);
    ++polygons;
    // The camera looks at the centre; points project to the plane at unit depth.
    const dvec3 fwd = glm::normalize(centre);
    const dvec3 right = glm::normalize(glm::cross(fwd, std::abs(fwd.y) < 0.9 ? dvec3(0, 1, 0) : dvec3(1, 0, 0)));
    const dvec3 up = glm::cross(right, fwd);
    auto project = [&](dvec3 p) { return dvec2(glm::dot(p, right), glm::dot(p, up)) / glm::dot(p, fwd); };
    // A near, elongated particle can span more than a hemisphere around the centre's direction;
    // one image plane cannot show it (the rasterizer clips instead): such trials are skipped.
    bool projectable = true;
    for (int v = 0; v < PROXY_VERTICES; ++v) {
      const dvec3 c(P::silhouettePolygonVertex(centre, ax, ay, az, v));
      projectable = projectable && glm::dot(c, fwd) > 0.2 * glm::length(c);
    }
    if (!projectable) {
      ++wide;
      continue;
    }
    // The polygon's corners from the fan: vertex 0, then the second corner of each triangle, then
    // the last triangle's third.
    std::vector<int> cornerVertices = {0};
    for (int t = 0; t < PROXY_POLYGON_TRIANGLES; ++t) cornerVertices.push_back(3 * t + 1);
    cornerVertices.push_back(3 * PROXY_POLYGON_TRIANGLES - 1);
    std::vector<dvec2> polygon;
    std::vector<dvec3> corners;
    for (int v : cornerVertices) {
      const glm::dvec4 c = P::silhouettePolygonVertex(centre, ax, ay, az, v);
      corners.push_back(dvec3(c));
      polygon.push_back(project(dvec3(c)));
    }
    ASSERT_EQ(int(polygon.size()), PROXY_SIDES);
    // Every triangle of the fan is wound as a face turned away from the camera, which culling
    // the front faces keeps: an outward normal cross(b - a, c - a) pointing away from the camera
    // at the origin, cross(b - a, c - a) . a > 0 (on the screen, clockwise in Vulkan's
    // framebuffer, as NearProxyIsItsRectangleWoundAsABackFace checks for the near proxy).
    ASSERT_EQ(PROXY_VERTICES, 3 * PROXY_POLYGON_TRIANGLES);
    for (int t = 0; t < PROXY_POLYGON_TRIANGLES; ++t) {
      dvec3 v[3];
      for (int k = 0; k < 3; ++k) v[k] = dvec3(P::silhouettePolygonVertex(centre, ax, ay, az, 3 * t + k));
      EXPECT_GT(glm::dot(glm::cross(v[1] - v[0], v[2] - v[0]), v[0]), 0.0) << "triangle " << t << " wound like a near face";
    }
    // Orientation of the projected polygon, then containment of silhouette and surface points.
    double area2 = 0.0;
    for (int i = 0; i < PROXY_SIDES; ++i) area2 += cross2(polygon[i], polygon[(i + 1) % PROXY_SIDES]);
    const double orientation = area2 > 0.0 ? 1.0 : -1.0;
    const double extent = std::sqrt(std::abs(area2));
    auto inside = [&](dvec2 q) {
      for (int i = 0; i < PROXY_SIDES; ++i) {
        const dvec2 a = polygon[i], b = polygon[(i + 1) % PROXY_SIDES];
        if (orientation * cross2(b - a, q - a) < -kInsideEpsilon * extent * extent) return false;
      }
      return true;
    };
    int outside = 0;
    const double n2 = glm::dot(e, e);
    const dvec3 en = e / std::sqrt(n2);
    const dvec3 su = glm::normalize(glm::cross(en, dvec3(0.3, 0.5, 0.7)));
    const dvec3 sv = glm::cross(en, su);
    std::vector<dvec2> silhouette;
    for (int k = 0; k < 720; ++k) {
      const double phi = 2.0 * P::PARTICLE_PI * k / 720.0;
      const dvec3 x = e / n2 + (su * std::cos(phi) + sv * std::sin(phi)) * std::sqrt(1.0 - 1.0 / n2);
      silhouette.push_back(project(centre + ax * x.x + ay * x.y + az * x.z));
      outside += inside(silhouette.back()) ? 0 : 1;
    }
    for (int k = 0; k < 500; ++k) {
      const dvec3 x = unitVector();
      outside += inside(project(centre + ax * x.x + ay * x.y + az * x.z)) ? 0 : 1;
    }
    if (outside > 0 && firstBad < 0) {
      firstBad = trial;
      std::printf("trial %d: %d points outside; camera at %.3f radii (unit frame), centre distance %.0f m, radii %.0f %.0f %.0f\n",
                  trial, outside, std::sqrt(n2), distance, radii.x, radii.y, radii.z);
    }
    totalOutside += outside;
    double silhouetteArea2 = 0.0;
    for (size_t i = 0; i < silhouette.size(); ++i) silhouetteArea2 += cross2(silhouette[i], silhouette[(i + 1) % silhouette.size()]);
    worstRatio = std::max(worstRatio, std::abs(area2 / silhouetteArea2));
    sumRatio += std::abs(area2 / silhouetteArea2);
  }
  EXPECT_EQ(totalOutside, 0) << "points of the ellipsoid outside its polygon (first in trial " << firstBad << ")";
  EXPECT_GT(polygons - wide, 200);
  EXPECT_GT(nearOnes, 5);
  EXPECT_LT(worstRatio, kMaxAreaRatio);
  const double meanRatio = sumRatio / std::max(polygons - wide, 1);
  EXPECT_LT(meanRatio, kMaxMeanAreaRatio);
  std::printf("silhouette polygons: %d (%d too wide to project; near ones %d), area / silhouette area: worst %.4f, mean %.4f\n",
              polygons, wide, nearOnes, worstRatio, meanRatio);
}

}  // namespace
}  // namespace cumulus::clouds
