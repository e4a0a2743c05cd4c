#include "image/tonemap.hpp"

#include "shared/prelude.h"

#include "common/parallel.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <new>
#include <string>

namespace cumulus::image {
namespace {

namespace hashing {
CUMULUS_SHADER_TYPES(double)
#include "lib/hash.glsl"
}  // namespace hashing
// Neighbouring pixels get unrelated dither without any state.
uint32_t mix32(uint32_t h) { return hashing::hashLowbias32(h); }

// Uniform in [0,1) from the top 24 bits (exactly representable as double).
double unitFromHash(uint32_t h) { return hashing::hashUnit24(h); }

}  // namespace

const char* toString(ToneCurve curve) {
  switch (curve) {
    case ToneCurve::Filmic: return "filmic";
    case ToneCurve::Linear: return "linear";
  }
  return "unknown";
}

Result<ToneCurve> parseToneCurve(std::string_view name) {
  if (name == "filmic") return ToneCurve::Filmic;
  if (name == "linear") return ToneCurve::Linear;
  return makeError(ErrorKind::InvalidArgument,
                   "unknown tone curve '" + std::string(name) + "' (expected 'filmic' or 'linear')");
}

Status validate(const ToneMapSettings& settings) {
  if (settings.bits != 8 && settings.bits != 16)
    return makeError(ErrorKind::InvalidArgument,
                     "output bit depth must be 8 or 16, got " + std::to_string(settings.bits));
  if (!std::isfinite(settings.exposure_ev) || std::abs(settings.exposure_ev) > kMaxAbsExposureEv)
    return makeError(ErrorKind::InvalidArgument, "exposure_ev must be finite and within +-64, got " +
                                                     std::to_string(settings.exposure_ev));
  if (settings.curve != ToneCurve::Filmic && settings.curve != ToneCurve::Linear)
    return makeError(ErrorKind::InvalidArgument, "unknown tone curve value");
  return {};
}

double applyToneCurve(ToneCurve curve, double linear) {
  // !(x > 0) also catches NaN: a NaN from a shader bug shows as black instead of poisoning the
  // rest of the pipeline (and the float->int conversion, which would be undefined).
  if (!(linear > 0.0)) return 0.0;
  if (std::isinf(linear)) return 1.0;  // the rational curve would give inf/inf = NaN
  switch (curve) {
    case ToneCurve::Filmic: {
      const double x = linear;
      // The denominator has no real roots (0.59^2 < 4*2.43*0.14), so this never divides by 0,
      // and the derivative is positive for x >= 0, so the clamped curve is monotonic.
      const double y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
      return std::clamp(y, 0.0, 1.0);
    }
    case ToneCurve::Linear: return std::min(linear, 1.0);
  }
  return 0.0;
}

double srgbEncode(double linear01) {
  if (!(linear01 > 0.0)) return 0.0;
  if (linear01 >= 1.0) return 1.0;
  if (linear01 <= 0.0031308) return 12.92 * linear01;
  return 1.055 * std::pow(linear01, 1.0 / 2.4) - 0.055;
}

double srgbDecode(double encoded01) {
  if (!(encoded01 > 0.0)) return 0.0;
  if (encoded01 >= 1.0) return 1.0;
  // Break at the image of the encode's break point (0.0404499...) rather than the published
  // 0.04045, so decode(encode(x)) == x up to rounding on both sides of it.
  if (encoded01 <= 12.92 * 0.0031308) return encoded01 / 12.92;
  return std::pow((encoded01 + 0.055) / 1.055, 2.4);
}

double exposureScale(double exposure_ev) { return std::exp2(exposure_ev); }

double displayEncode(double linear, double exposure_scale, ToneCurve curve) {
  return srgbEncode(applyToneCurve(curve, linear * exposure_scale));
}

uint32_t quantize(double encoded01, int bits, bool dither, uint32_t x, uint32_t y, uint32_t channel) {
  assert(bits >= 1 && bits <= 16);
  bits = std::clamp(bits, 1, 16);
  const uint32_t maxCode = (uint32_t(1) << bits) - 1;
  if (!(encoded01 > 0.0)) return 0;
  if (encoded01 >= 1.0) return maxCode;

  double code = encoded01 * double(maxCode);
  if (dither) {
    // Two independent uniforms from different keys; their difference is triangular on (-1, 1).
    const uint32_t base = mix32(x ^ mix32(y ^ mix32(channel * 2u + 0x9e3779b9u)));
    const double u1 = unitFromHash(mix32(base ^ 0x68bc21ebu));
    const double u2 = unitFromHash(mix32(base ^ 0x02e5be93u));
    code += u1 - u2;
  }
  const double rounded = std::floor(code + 0.5);
  return uint32_t(std::clamp(rounded, 0.0, double(maxCode)));
}

uint32_t toneMapValue(double linear, const ToneMapSettings& settings, uint32_t x, uint32_t y, uint32_t channel) {
  return quantize(displayEncode(linear, exposureScale(settings.exposure_ev), settings.curve), settings.bits,
                  settings.dither, x, y, channel);
}

Result<std::vector<uint16_t>> toneMapRgb(const FloatImage& image, const ToneMapSettings& settings) {
  CUMULUS_TRY(validate(image));
  CUMULUS_TRY(validate(settings));
  const double scale = exposureScale(settings.exposure_ev);
  std::vector<uint16_t> codes;
  try {
    codes.resize(image.pixelCount() * 3);
  } catch (const std::bad_alloc&) {
    return makeError(ErrorKind::Internal, "out of memory tone mapping a " + std::to_string(image.width) + "x" +
                                              std::to_string(image.height) + " image");
  }
  // Rows on every core: each pixel's code depends only on its value and position (the dither is
  // a hash of it), so the result is the same however the rows are shared out.
  parallelFor(image.height, [&](int y) {
    for (int x = 0; x < image.width; ++x) {
      const float* p = image.pixel(x, y);
      uint16_t* out = codes.data() + (size_t(y) * size_t(image.width) + size_t(x)) * 3;
      for (uint32_t c = 0; c < 3; ++c)
        out[c] = uint16_t(quantize(displayEncode(p[c], scale, settings.curve), settings.bits, settings.dither,
                                   uint32_t(x), uint32_t(y), c));
    }
  });
  return codes;
}

}  // namespace cumulus::image
