// The Monte Carlo reference of the particle field (clouds/reference.hpp) against what can be
// computed another way: single scattering of one particle by quadrature (homogeneous, and
// through the reference particle's density), all orders of one homogeneous sphere by an
// independent path tracer of a sphere alone, and its determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "clouds/field.hpp"
#include "clouds/reference.hpp"
#include "clouds/silhouette_lib.hpp"
#include "lut/noise.hpp"
#include "lut/particle.hpp"

using namespace cumulus;

namespace {

constexpr double kPi = 3.14159265358979323846;

// One particle: radius R at distance D in front of a camera looking along -Z.
lut::gpu::CloudParticle sphere(double radius_m, double distance_m, double extinction, double cut = -1.0, double rotation = 0.0) {
  lut::gpu::CloudParticle p{};
  p.centre_m = glm::vec4(0.0f, 0.0f, float(-distance_m), float(extinction));
  p.axisX = glm::vec4(1, 0, 0, float(radius_m));
  p.axisY = glm::vec4(0, 1, 0, float(radius_m));
  p.axisZ = glm::vec4(0, 0, 1, float(radius_m));
  p.extra = glm::vec4(float(rotation), float(cut), 0.0f, 0.0f);
  return p;
}

clouds::FieldReferenceView view(int size, double tanHalf) {
  clouds::FieldReferenceView v;
  v.width = v.height = size;
  v.tanHalfX = v.tanHalfY = tanHalf;
  return v;
}

glm::dvec3 pixelRay(const clouds::FieldReferenceView& v, double x, double y) {
  return glm::normalize(v.forward + v.right * (v.tanHalfX * (2.0 * x / v.width - 1.0)) + v.up * (v.tanHalfY * (1.0 - 2.0 * y / v.height)));
}

double hg(double g, double mu) {
  const double d = 1.0 + g * g - 2.0 * g * mu;
  return (1.0 - g * g) / (4.0 * kPi * d * std::sqrt(d));
}

// Distance from p inside the unit-radius sphere at c (radius r) to its surface along unit d.
double exitDistance(glm::dvec3 p, glm::dvec3 d, glm::dvec3 c, double r) {
  const glm::dvec3 q = p - c;
  const double b = glm::dot(q, d), cc = glm::dot(q, q) - r * r;
  return std::max(-b + std::sqrt(std::max(b * b - cc, 0.0)), 0.0);
}

// The rim measure (1 - rho^2) a billow's edge lies at for outline noise n: the middle of the
// narrowest transition at full detail (lib/silhouette.glsl, silhouetteCoverage).
double billowRim(double n) {
  return 0.5 * clouds::outline::SIL_SOFTNESS + (clouds::outline::SIL_DEPTH - clouds::outline::SIL_SOFTNESS) * (1.0 - n);
}

double sumOf(const std::vector<float>& v) {
  double s = 0.0;
  for (float x : v) s += x;
  return s;
}

}  // namespace

// Single scattering of one sphere, by quadrature along each pixel's rays (6 x 6 per pixel, the
// same area the reference's jittered samples cover), against the reference's first-order image
// summed over the frame. The sum's Monte Carlo standard error, measured over 8 seeds, is 0.4 %
// at this sample count (the seeds' mean is within 0.2 % of the quadrature); kSingleTolerance
// leaves room for 5 of them.
TEST(FieldReference, SingleScatteringOfOneParticleMatchesQuadrature) {
  constexpr double kSingleTolerance = 0.02;
  const double radius = 500.0, distance = 3000.0;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.6, 0.3, -1.0));  // behind the particle, off to a side
  const clouds::FieldReferenceView v = view(12, 0.2);
  const lut::DensityVolume volume = lut::makeDensityVolume(lut::ParticleSettings{});
  enum class Medium { Homogeneous, Density, Billowed };
  double densitySum = 0.0;
  for (Medium medium : {Medium::Homogeneous, Medium::Density, Medium::Billowed}) {
    const bool homogeneous = medium == Medium::Homogeneous;
    // Optical depth ~2 through the middle either way.
    const double extinction = homogeneous ? 2.0 / (2.0 * radius * clouds::kMeanChordDensity) : 2.0 / (2.0 * radius * 0.5);
    auto p = sphere(radius, distance, extinction, -0.5, 0.7);
    const uint32_t seed = 4321u;
    p.column.z = float(seed);
    clouds::FieldReferenceSettings s;
    s.samplesPerPixel = 1024;
    if (!homogeneous) s.density = &volume;
    s.billows = medium == Medium::Billowed;
    const auto img = clouds::renderFieldReference({p}, toSun, v, s);
    // The medium along a ray, as the reference defines it. The billowed solid: inside where
    // 1 - |q|^2 exceeds the rim that the outline's noise at q's direction moves it to.
    const glm::dvec3 c(0.0, 0.0, -distance);
    const double cosR = std::cos(0.7), sinR = std::sin(0.7);
    auto sigmaAt = [&](glm::dvec3 x) {
      const glm::dvec3 q = (x - c) / radius;
      if (glm::dot(q, q) >= 1.0 || q.y < -0.5) return 0.0;
      if (homogeneous) return extinction * clouds::kMeanChordDensity;
      if (medium == Medium::Billowed) {
        const double noise = clouds::outline::silhouetteNoise(glm::normalize(q), seed);
        const double rim = billowRim(noise);
        if (1.0 - glm::dot(q, q) <= rim) return 0.0;
      }
      return extinction * volume.sample(glm::dvec3(q.x * cosR + q.z * sinR, q.y, -q.x * sinR + q.z * cosR));
    };
    auto depth = [&](glm::dvec3 o, glm::dvec3 d, double length, int steps) {
      double tau = 0.0;
      for (int i = 0; i < steps; ++i) tau += sigmaAt(o + d * ((i + 0.5) * length / steps)) * length / steps;
      return tau;
    };
    double expected = 0.0;
    constexpr int kSub = 6, kSteps = 200;
    for (int y = 0; y < v.height; ++y)
      for (int x = 0; x < v.width; ++x)
        for (int j = 0; j < kSub; ++j)
          for (int i = 0; i < kSub; ++i) {
            const glm::dvec3 d = pixelRay(v, x + (i + 0.5) / kSub, y + (j + 0.5) / kSub);
            const double b = glm::dot(c, d), disc = b * b - (glm::dot(c, c) - radius * radius);
            if (disc <= 0.0) continue;
            const double t0 = b - std::sqrt(disc), t1 = b + std::sqrt(disc), dt = (t1 - t0) / kSteps;
            double tauView = 0.0, sum = 0.0;
            for (int k = 0; k < kSteps; ++k) {
              const glm::dvec3 at = d * (t0 + (k + 0.5) * dt);
              const double sigma = sigmaAt(at);
              if (sigma > 0.0) {
                const double toExit = exitDistance(at, toSun, c, radius);
                sum += sigma * dt * std::exp(-(tauView + 0.5 * sigma * dt)) * std::exp(-depth(at, toSun, toExit, 64));
              }
              tauView += sigma * dt;
            }
            expected += sum * hg(s.gSun, glm::dot(toSun, d)) / (kSub * kSub);
          }
    const double got = sumOf(img.single);
    std::printf("%s: single scattering summed over the frame %.5f, quadrature %.5f (ratio %.4f); multiple %.5f\n",
                homogeneous ? "homogeneous" : medium == Medium::Density ? "particle density" : "billowed particle density", got,
                expected, got / expected, sumOf(img.multiple));
    EXPECT_NEAR(got / expected, 1.0, kSingleTolerance);
    // The billows take the outer shell where the noise is low: visibly less light than the whole
    // particle's (in projection they take ~21 % of the disc, its dimmest part here: -7.5 %).
    if (medium == Medium::Density) densitySum = expected;
    if (medium == Medium::Billowed) {
      EXPECT_LT(expected, 0.95 * densitySum);
    }
  }
}

// All orders of one homogeneous sphere (optical radius 10, lit from behind the camera's side)
// against a path tracer of that sphere alone (analytic exits, no grid, no chords): the same
// estimator, a different implementation of the medium. Within 4 combined standard errors.
TEST(FieldReference, OneSphereMatchesAPathTracerOfTheSphereAlone) {
  const double radius = 400.0, distance = 2000.0, sigma = 10.0 / radius;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(-0.4, 0.5, 1.0));
  const clouds::FieldReferenceView v = view(8, 0.22);
  clouds::FieldReferenceSettings s;
  s.samplesPerPixel = 6000;
  const auto img = clouds::renderFieldReference({sphere(radius, distance, sigma / clouds::kMeanChordDensity)}, toSun, v, s);
  const glm::dvec3 c(0.0, 0.0, -distance);
  lut::Pcg32 rng(7);
  double single = 0.0, multiple = 0.0, singleSq = 0.0, multipleSq = 0.0;
  const int n = v.width * v.height * s.samplesPerPixel;
  for (int i = 0; i < n; ++i) {
    const int pixel = i % (v.width * v.height);
    glm::dvec3 d = pixelRay(v, pixel % v.width + rng.uniform(), pixel / v.width + rng.uniform());
    glm::dvec3 o(0.0);
    double a = 0.0, b = 0.0;
    // Into the sphere first (the camera is outside it).
    const double bb = glm::dot(c - o, d), disc = bb * bb - (glm::dot(c - o, c - o) - radius * radius);
    if (disc > 0.0 && bb - std::sqrt(disc) > 0.0) {
      o = d * (bb - std::sqrt(disc));
      for (int k = 0; k < 100000; ++k) {
        const double t = -std::log(1.0 - rng.uniform()) / sigma;
        if (t >= exitDistance(o, d, c, radius)) break;
        o += d * t;
        (k == 0 ? a : b) += std::exp(-sigma * exitDistance(o, toSun, c, radius)) * hg(s.gSun, glm::dot(toSun, d));
        const double u = (1.0 - s.gGather * s.gGather) / (1.0 - s.gGather + 2.0 * s.gGather * rng.uniform());
        const double cosT = std::clamp((1.0 + s.gGather * s.gGather - u * u) / (2.0 * s.gGather), -1.0, 1.0);
        const double phi = 2.0 * kPi * rng.uniform(), sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
        const glm::dvec3 t1 = glm::normalize(glm::cross(d, std::abs(d.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0)));
        d = glm::normalize(d * cosT + (t1 * std::cos(phi) + glm::cross(d, t1) * std::sin(phi)) * sinT);
      }
    }
    single += a;
    multiple += b;
    singleSq += a * a;
    multipleSq += b * b;
  }
  // Per-pixel means summed over the frame, as the reference's image; standard errors of the sums.
  const double pixelSamples = s.samplesPerPixel;
  auto sumAndError = [&](double sum, double sumSq) {
    const double mean = sum / n, var = std::max(sumSq / n - mean * mean, 0.0);
    return std::pair{sum / pixelSamples, std::sqrt(var * n) / pixelSamples};
  };
  const auto [expectSingle, errSingle] = sumAndError(single, singleSq);
  const auto [expectMultiple, errMultiple] = sumAndError(multiple, multipleSq);
  const double gotSingle = sumOf(img.single), gotMultiple = sumOf(img.multiple);
  std::printf("one sphere: single %.5f vs %.5f +- %.5f, multiple %.5f vs %.5f +- %.5f; %.1f scatterings per path\n", gotSingle,
              expectSingle, errSingle, gotMultiple, expectMultiple, errMultiple, double(img.scatterings) / double(img.paths));
  EXPECT_NEAR(gotSingle, expectSingle, 4.0 * std::sqrt(2.0) * errSingle);
  EXPECT_NEAR(gotMultiple, expectMultiple, 4.0 * std::sqrt(2.0) * errMultiple);
  EXPECT_GT(gotMultiple, gotSingle);  // optical radius 10: most of the light has scattered more than once
}

// Same inputs, same bytes (whatever the threads do); another seed, other samples.
TEST(FieldReference, SameInputsSameBytes) {
  clouds::CloudSettings cs;
  cs.coverage = 0.5;
  cs.seed = 3;
  const auto particles = clouds::buildParticles(cs, glm::dvec3(0.0, 2.0, 0.0));
  clouds::FieldReferenceView v = view(24, 0.4);
  v.forward = glm::normalize(glm::dvec3(0.0, 0.4, -1.0));
  v.up = glm::normalize(glm::cross(v.right, v.forward));
  const lut::DensityVolume volume = lut::makeDensityVolume(lut::ParticleSettings{});
  clouds::FieldReferenceSettings s;
  s.samplesPerPixel = 2;
  s.density = &volume;
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.5, -0.8));
  const auto a = clouds::renderFieldReference(particles, toSun, v, s);
  const auto b = clouds::renderFieldReference(particles, toSun, v, s);
  ASSERT_EQ(a.single.size(), b.single.size());
  EXPECT_EQ(0, std::memcmp(a.single.data(), b.single.data(), a.single.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(a.multiple.data(), b.multiple.data(), a.multiple.size() * sizeof(float)));
  EXPECT_GT(sumOf(a.single) + sumOf(a.multiple), 0.0);  // the view holds clouds
  s.seed = 2;
  const auto c = clouds::renderFieldReference(particles, toSun, v, s);
  EXPECT_NE(0, std::memcmp(a.multiple.data(), c.multiple.data(), a.multiple.size() * sizeof(float)));
}
