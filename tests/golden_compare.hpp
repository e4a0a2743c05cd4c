#pragma once
// How an image is compared with its golden (tests/golden/*.exr): shared by the golden tests and
// the container tests, whose goldens are the host build's images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "image/exr.hpp"
#include "image/metrics.hpp"

namespace cumulus::test {

// Radiance above this is clamped in both images before comparing: only the 1-2 pixels of the
// solar disk (~2e4) exceed it, and whether a pixel straddling the disk's edge counts as inside
// may differ on other devices; the sky itself peaks near 1.
inline constexpr float kCompareClamp = 4.0f;
// lavapipe reproduces its goldens bit for bit (run to run, same build). Another conforming
// float device differs from the exact result by about what lavapipe does, which
// atmosphere_gpu_test bounds at ~2e-4 worst per texel (far less as an RMS); 5e-4 relative RMSE
// admits that, and still catches a 1 % change of the aerosol density (1.0e-3, checked by
// GoldenSky.ToleranceDetectsSmallModelChanges).
inline constexpr double kGoldenRelativeRmse = 5e-4;

inline image::FloatImage clamped(image::FloatImage img) {
  for (float& v : img.rgba) v = std::min(v, kCompareClamp);
  return img;
}

// Fails the test when `actual` differs from `expected` (both clamped) by more than `tolerance`
// relative RMSE, and then writes NAME.actual.exr and NAME.diff.exr to the test output directory.
inline void expectMatchesGolden(const std::string& name, const image::FloatImage& actual,
                                const image::FloatImage& expected, double tolerance = kGoldenRelativeRmse) {
  auto m = image::compare(clamped(actual), clamped(expected));
  ASSERT_TRUE(m.ok()) << name << ": " << m.error().message;
  std::printf("%s: relative RMSE %.3g, PSNR %.1f dB, max error %.3g\n", name.c_str(), m->relativeRmse, m->psnr_db,
              m->maxAbsError);
  if (m->relativeRmse <= tolerance) return;
  const std::filesystem::path out(CUMULUS_TEST_OUT_DIR);
  std::filesystem::create_directories(out);
  (void)image::writeExr(out / (name + ".actual.exr"), actual, image::ExrPixelType::Float, {});
  (void)image::writeExr(out / (name + ".diff.exr"), image::diffImage(clamped(actual), clamped(expected)),
                        image::ExrPixelType::Float, {});
  ADD_FAILURE() << name << " differs from its golden: relative RMSE " << m->relativeRmse << " > " << tolerance
                << "; actual and diff written to " << out;
}

}  // namespace cumulus::test
