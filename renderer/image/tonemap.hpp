#pragma once
// Display transform for 8/16-bit output: exposure -> tone curve -> sRGB encoding -> quantisation
// with deterministic dither. Everything here is a pure function of its arguments, so the same
// image and settings always give the same codes.
#include <cstdint>
#include <string_view>
#include <vector>

#include "common/result.hpp"
#include "image/image.hpp"

namespace cumulus::image {

// Filmic = ACES fitted curve of K. Narkowicz (2015), x(2.51x+0.03)/(x(2.43x+0.59)+0.14), applied
// per channel and clamped to [0,1]; it reaches 1 at x ~= 7.24. Linear = clamp to [0,1].
enum class ToneCurve { Filmic, Linear };

struct ToneMapSettings {
  double exposure_ev = 0.0;  // linear values are multiplied by 2^exposure_ev before the curve
  ToneCurve curve = ToneCurve::Filmic;
  int bits = 8;  // 8 or 16
  bool dither = true;
};

// Exposure limit accepted by validate(): beyond +-64 EV every rendered radiance maps to black or
// white, so a larger value is a units mistake rather than a creative choice.
inline constexpr double kMaxAbsExposureEv = 64.0;

const char* toString(ToneCurve curve);  // "filmic", "linear"
Result<ToneCurve> parseToneCurve(std::string_view name);  // inverse of toString; else InvalidArgument
Status validate(const ToneMapSettings& settings);           // bits 8/16, finite bounded exposure

// Curve applied after exposure. Negative and NaN input is treated as 0 (no light), +inf as 1.
double applyToneCurve(ToneCurve curve, double linear);
// IEC 61966-2-1 piecewise sRGB transfer; input clamped to [0,1].
double srgbEncode(double linear01);
double srgbDecode(double encoded01);  // inverse of srgbEncode on [0,1] (up to rounding)

double exposureScale(double exposure_ev);  // 2^exposure_ev
// Linear value -> sRGB-encoded display value in [0,1]: v*exposure_scale -> curve -> sRGB.
double displayEncode(double linear, double exposure_scale, ToneCurve curve);

// Quantises an encoded value in [0,1] to an integer code in [0, 2^bits - 1] (bits 1..16),
// rounding to nearest. Dither adds triangular-PDF noise of +-1 LSB from a deterministic integer
// hash of (x, y, channel) — no RNG state, so the same image always gives the same bytes; TPDF
// makes the mean code equal the exact value (no banding bias). Exactly 0 and 1 (and anything
// beyond, or NaN -> 0) are never dithered, so black stays black and clipped white stays white.
uint32_t quantize(double encoded01, int bits, bool dither, uint32_t x, uint32_t y, uint32_t channel);

// Maps one linear value to an integer code: v*2^exposure_ev -> curve -> sRGB -> quantise with
// dither. For whole images use toneMapRgb, which computes 2^exposure_ev once.
uint32_t toneMapValue(double linear, const ToneMapSettings& settings, uint32_t x, uint32_t y, uint32_t channel);

// Codes for R,G,B of every pixel (alpha dropped), row-major from the top, 3 per pixel.
Result<std::vector<uint16_t>> toneMapRgb(const FloatImage& image, const ToneMapSettings& settings);

}  // namespace cumulus::image
