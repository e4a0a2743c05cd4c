#pragma once
// Image comparison for golden tests and convergence checks, over R,G,B only (alpha ignored).
#include "common/result.hpp"
#include "image/image.hpp"

namespace cumulus::image {

struct Metrics {
  double rmse;           // sqrt(mean over RGB samples of (a-r)^2)
  double relativeRmse;   // rmse / sqrt(mean r^2); 0 if both are 0, +inf if only the reference is 0
  double psnr_db;        // 20 log10(peak / rmse), peak = max reference RGB value; +inf when
                         // rmse == 0, -inf when the reference has no positive value
  double maxAbsError;    // max |a-r|
  double meanReference;  // mean reference RGB value
};

// Images of different size (or malformed) -> InvalidArgument. Two empty images compare as equal.
// NaN samples propagate into the sums, so a NaN anywhere shows up as a NaN metric, not a pass.
Result<Metrics> compare(const FloatImage& actual, const FloatImage& reference);

// |a-r| per RGB channel, alpha 1. The sizes must match (asserted; an empty image otherwise).
FloatImage diffImage(const FloatImage& actual, const FloatImage& reference);

}  // namespace cumulus::image
