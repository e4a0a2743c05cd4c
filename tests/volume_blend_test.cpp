// Volume-aware blending's merge rules (shaders/lib/volume_blend.glsl, compiled in double)
// against a brute-force emission-absorption ray march.
#include <gtest/gtest.h>

#include "clouds/volume_blend_lib.hpp"
#include "emission_march.hpp"
#include "lut/noise.hpp"

namespace cumulus::clouds {
namespace {

using test::Segment;

// 20000 steps over at most ~12 m with sigma <= 3 per m (the fog test: 1000 m in 0.05 m steps,
// sigma <= 0.12 per m): the march's own error (O(step^2) per boundary, see emission_march.hpp) is
// below 1e-7; the merge of two homogeneous segments is exact, so what remains is rounding.
constexpr int kMarchSteps = 20000;
constexpr double kExactTolerance = 1e-6;
// Three random overlapping particles (seed 5, 300 triples): worst error measured 0.052 of the
// largest source with volume-aware blending (0.235 with the merged layer homogenised in one part),
// 0.54 with alpha blending; mean in the test output.
constexpr double kThreeParticleTolerance = 0.1;

ref::VolumeLayer layerOf(const Segment& s) {
  const double tau = s.sigma * (s.back_m - s.front_m);
  return ref::vbLayer(s.front_m, s.back_m, tau, glm::dvec3(s.source * ref::vbOpacity(tau)));
}

// Blends segments given back to front; returns (radiance, transmittance) of the red channel.
std::pair<double, double> blend(const std::vector<Segment>& backToFront) {
  ref::VolumeBlendState st = ref::vbEmpty();
  for (const auto& s : backToFront) st = ref::vbAdd(st, layerOf(s));
  const glm::dvec4 r = ref::vbResolve(st);
  return {r.x, r.w};
}

std::pair<double, double> alphaBlend(const std::vector<Segment>& backToFront) {
  glm::dvec4 acc(0.0, 0.0, 0.0, 1.0);
  for (const auto& s : backToFront) acc = ref::vbOver(acc, layerOf(s));
  return {acc.x, acc.w};
}

Segment randomSegment(lut::Pcg32& rng) {
  const double front = 1.0 + 6.0 * rng.uniform();
  return {front, front + 0.2 + 4.0 * rng.uniform(), 0.05 + 2.95 * rng.uniform(), 0.2 + 4.0 * rng.uniform()};
}

TEST(VolumeBlend, TwoOverlappingSegmentsMatchTheRayMarch) {
  lut::Pcg32 rng(7);
  int overlapping = 0;
  double worstAlpha = 0.0;
  for (int i = 0; i < 500; ++i) {
    Segment a = randomSegment(rng), b = randomSegment(rng);
    // Back to front by centre, as the particle pass orders them.
    if (a.front_m + a.back_m < b.front_m + b.back_m) std::swap(a, b);
    const auto march = test::marchEmissionAbsorption({a, b}, kMarchSteps);
    const auto [radiance, transmittance] = blend({a, b});
    EXPECT_NEAR(radiance, march.radiance, kExactTolerance * std::max(1.0, march.radiance)) << i;
    EXPECT_NEAR(transmittance, march.transmittance, kExactTolerance) << i;
    if (a.front_m < b.back_m && b.front_m < a.back_m) {
      ++overlapping;
      worstAlpha = std::max(worstAlpha, std::abs(alphaBlend({a, b}).first - march.radiance));
    }
  }
  EXPECT_GT(overlapping, 200);
  // Plain alpha blending is not a merge: on the same cases it is far off, so the test can fail.
  EXPECT_GT(worstAlpha, 0.1);
}

TEST(VolumeBlend, ContainedAndDisjointSegments) {
  // b inside a, both orders of arrival.
  const Segment a{2.0, 8.0, 0.5, 1.0}, b{4.0, 5.0, 2.0, 3.0};
  const auto march = test::marchEmissionAbsorption({a, b}, kMarchSteps);
  for (const auto& order : {std::vector<Segment>{a, b}, std::vector<Segment>{b, a}}) {
    const auto [radiance, transmittance] = blend(order);
    EXPECT_NEAR(radiance, march.radiance, kExactTolerance);
    EXPECT_NEAR(transmittance, march.transmittance, kExactTolerance);
  }
  // Disjoint: volume-aware blending is exactly "over".
  const Segment far{10.0, 12.0, 1.0, 2.0}, near{3.0, 4.0, 0.7, 0.5};
  const auto v = blend({far, near});
  const auto o = alphaBlend({far, near});
  EXPECT_NEAR(v.first, o.first, 1e-12);
  EXPECT_NEAR(v.second, o.second, 1e-12);
  EXPECT_NEAR(v.first, test::marchEmissionAbsorption({far, near}, kMarchSteps).radiance, kExactTolerance);
  // Arriving out of order (wholly behind the open layer) still lands behind it.
  const auto late = blend({near, far});
  EXPECT_NEAR(late.first, o.first, 1e-12);
}

TEST(VolumeBlend, MergeIsSymmetricAndConservesOpticalDepth) {
  lut::Pcg32 rng(11);
  for (int i = 0; i < 200; ++i) {
    Segment a = randomSegment(rng), b = randomSegment(rng);
    const double length_m = b.back_m - b.front_m;
    b.front_m = a.front_m + 0.5 * (a.back_m - a.front_m);  // overlapping (moved whole: a segment's front stays before its back)
    b.back_m = b.front_m + length_m;
    const ref::VolumeLayer ab = ref::vbMerge(layerOf(a), layerOf(b)), ba = ref::vbMerge(layerOf(b), layerOf(a));
    EXPECT_NEAR(ab.radiance.x, ba.radiance.x, 1e-12);
    EXPECT_DOUBLE_EQ(ab.tau, layerOf(a).tau + layerOf(b).tau);
    EXPECT_DOUBLE_EQ(ab.front_m, std::min(a.front_m, b.front_m));
    EXPECT_DOUBLE_EQ(ab.back_m, std::max(a.back_m, b.back_m));
  }
  // Same source everywhere: the merged layer sends that source times its opacity, whatever
  // the densities (a grey medium is a grey medium).
  const Segment a{1.0, 4.0, 0.3, 2.0}, b{2.0, 6.0, 1.7, 2.0};
  const ref::VolumeLayer m = ref::vbMerge(layerOf(a), layerOf(b));
  EXPECT_NEAR(m.radiance.x, 2.0 * ref::vbOpacity(m.tau), 1e-12);
}

TEST(VolumeBlend, ThreeParticlesStayCloseToTheMarch) {
  // Beyond two, a merged layer keeps one source and two parts of extinction (the approximation): measured, not exact.
  lut::Pcg32 rng(5);
  double worst = 0.0, worstAlpha = 0.0, sum = 0.0, sumAlpha = 0.0;
  for (int i = 0; i < 300; ++i) {
    std::vector<Segment> s = {randomSegment(rng), randomSegment(rng), randomSegment(rng)};
    std::sort(s.begin(), s.end(), [](const Segment& x, const Segment& y) { return x.front_m + x.back_m > y.front_m + y.back_m; });
    const auto march = test::marchEmissionAbsorption(s, kMarchSteps);
    const double scale = std::max({s[0].source, s[1].source, s[2].source});
    const double e = std::abs(blend(s).first - march.radiance) / scale;
    const double ea = std::abs(alphaBlend(s).first - march.radiance) / scale;
    worst = std::max(worst, e), worstAlpha = std::max(worstAlpha, ea);
    sum += e, sumAlpha += ea;
  }
  EXPECT_LT(sum, 0.5 * sumAlpha) << "on average volume-aware blending is much closer";
  EXPECT_LT(worst, kThreeParticleTolerance);
  EXPECT_LT(worst, worstAlpha);
  std::printf("three particles, error / largest source: worst %.4f mean %.4f (volume-aware), worst %.4f mean %.4f (alpha)\n",
              worst, sum / 300.0, worstAlpha, sumAlpha / 300.0);
}

// Fog around the camera (the case the paper's method left out): a far, dense particle, then three
// fog particles, back to front by their chords' centres as the renderer orders particles. As the
// first of them ends just short of the far one (committing it behind) or just reaches it
// (merging), the picture should not jump. A merged layer homogenised over the whole union gave
// the far particle's optical depth to the fog in front, outweighing the fog particles that
// merged after it. Largest jump / error against the march, of the largest source, with the fog
// particles' fronts (0, 0, 0) (the camera inside all three), (0, 0.01, 0) and (0, 20, 20) m:
// one-part layer 0.165 / 0.222, 0.164 / 0.222, 0.003 / 0.068; two parts 0.008 / 0.051,
// 0.023 / 0.070, 0.017 / 0.061 (printed). The second case shows the split's limit: it ends the
// merge's first piece, here a 1 cm sliver, behind which the rest is homogenised again.
TEST(VolumeBlend, FogAroundTheCameraIsContinuousAndNearTheMarch) {
  constexpr double kFogJump = 0.05, kFogError = 0.09;
  const Segment far{300.0, 1000.0, 0.1, 3.0};
  const double scale = 3.0;  // the largest source
  for (const glm::dvec3 fronts : {glm::dvec3(0.0, 0.0, 0.0), glm::dvec3(0.0, 0.01, 0.0), glm::dvec3(0.0, 20.0, 20.0)}) {
    double worstJump = 0.0, worstError = 0.0, previous = -1.0;
    for (double reach = 280.0; reach <= 320.0; reach += 0.5) {
      std::vector<Segment> s = {{fronts.x, reach, 0.004, 1.0}, {fronts.y, 310.0, 0.006, 0.6}, {fronts.z, 290.0, 0.005, 0.8}};
      std::sort(s.begin(), s.end(), [](const Segment& a, const Segment& b) { return a.front_m + a.back_m > b.front_m + b.back_m; });
      s.insert(s.begin(), far);
      const double r = blend(s).first;
      worstError = std::max(worstError, std::abs(r - test::marchEmissionAbsorption(s, kMarchSteps).radiance) / scale);
      if (previous >= 0.0) worstJump = std::max(worstJump, std::abs(r - previous) / scale);
      previous = r;
    }
    std::printf("fog around the camera, fronts (%g, %g, %g) m: largest step %.4f, largest error against the march %.4f\n", fronts.x,
                fronts.y, fronts.z, worstJump, worstError);
    EXPECT_LT(worstJump, kFogJump);
    EXPECT_LT(worstError, kFogError);
  }
}

}  // namespace
}  // namespace cumulus::clouds
