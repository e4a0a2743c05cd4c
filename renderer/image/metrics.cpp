#include "image/metrics.hpp"

#include <cassert>
#include <cmath>
#include <limits>
#include <string>

namespace cumulus::image {

Result<Metrics> compare(const FloatImage& actual, const FloatImage& reference) {
  CUMULUS_TRY(validate(actual));
  CUMULUS_TRY(validate(reference));
  if (actual.width != reference.width || actual.height != reference.height)
    return makeError(ErrorKind::InvalidArgument, "cannot compare a " + std::to_string(actual.width) + "x" +
                                                     std::to_string(actual.height) + " image with a " +
                                                     std::to_string(reference.width) + "x" +
                                                     std::to_string(reference.height) + " reference");

  const double inf = std::numeric_limits<double>::infinity();
  const size_t samples = actual.pixelCount() * 3;
  if (samples == 0) return Metrics{0.0, 0.0, inf, 0.0, 0.0};

  // Summed per row and then across rows: partial sums stay of similar magnitude, which keeps
  // the error of the double accumulation far below anything the metrics are used to detect.
  double sumSquaredError = 0.0, sumSquaredReference = 0.0, sumReference = 0.0;
  double maxAbsError = 0.0;
  double peak = -inf;
  for (int y = 0; y < actual.height; ++y) {
    double rowSquaredError = 0.0, rowSquaredReference = 0.0, rowReference = 0.0;
    for (int x = 0; x < actual.width; ++x) {
      const float* a = actual.pixel(x, y);
      const float* r = reference.pixel(x, y);
      for (int c = 0; c < 3; ++c) {
        const double ref = r[c];
        const double diff = double(a[c]) - ref;
        rowSquaredError += diff * diff;
        rowSquaredReference += ref * ref;
        rowReference += ref;
        // A NaN difference makes the maximum NaN and keeps it there (every later > is false),
        // instead of being skipped by a plain max.
        const double absDiff = std::abs(diff);
        if (std::isnan(absDiff) || absDiff > maxAbsError) maxAbsError = absDiff;
        if (ref > peak) peak = ref;
      }
    }
    sumSquaredError += rowSquaredError;
    sumSquaredReference += rowSquaredReference;
    sumReference += rowReference;
  }

  const double n = double(samples);
  Metrics m{};
  m.rmse = std::sqrt(sumSquaredError / n);
  const double referenceRms = std::sqrt(sumSquaredReference / n);
  if (m.rmse == 0.0)
    m.relativeRmse = 0.0;
  else
    m.relativeRmse = referenceRms == 0.0 ? inf : m.rmse / referenceRms;
  // A reference with no positive value has no signal to measure noise against: -inf, not the
  // NaN that log10 of a negative peak would give.
  if (m.rmse == 0.0)
    m.psnr_db = inf;
  else
    m.psnr_db = peak > 0.0 ? 20.0 * std::log10(peak / m.rmse) : -inf;
  m.maxAbsError = maxAbsError;
  m.meanReference = sumReference / n;
  return m;
}

FloatImage diffImage(const FloatImage& actual, const FloatImage& reference) {
  assert(actual.width == reference.width && actual.height == reference.height);
  if (actual.width != reference.width || actual.height != reference.height || !validate(actual).ok() ||
      !validate(reference).ok())
    return FloatImage();
  FloatImage diff(actual.width, actual.height);
  for (size_t i = 0; i < diff.rgba.size(); i += 4) {
    for (size_t c = 0; c < 3; ++c)
      diff.rgba[i + c] = float(std::abs(double(actual.rgba[i + c]) - double(reference.rgba[i + c])));
    diff.rgba[i + 3] = 1.0f;
  }
  return diff;
}

}  // namespace cumulus::image
