#pragma once
// PNG output of tone-mapped FloatImages (and a decoder for tests and tools), entirely in memory.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "common/result.hpp"
#include "image/image.hpp"
#include "image/tonemap.hpp"

namespace cumulus::image {

// Tone maps `image` with `settings` (see tonemap.hpp) into an RGB PNG (alpha dropped: the sky is
// opaque) of settings.bits (8 or 16, else InvalidArgument) per sample. Writes a tEXt chunk for
// every entry of `text` plus "cumulus:exposure_ev", "cumulus:tone_curve", "cumulus:bits",
// "cumulus:dither" and "cumulus:transfer"="sRGB" (a `text` key equal to one of these ->
// InvalidArgument), and sRGB + matching gAMA/cHRM chunks. No tIME chunk, fixed zlib settings:
// identical input gives identical bytes.
// tEXt keys must be 1-79 printable Latin-1 characters without leading, trailing or double spaces
// (the PNG rule), values must not contain NUL; otherwise InvalidArgument. Values are stored as
// given; PNG defines tEXt as Latin-1, so UTF-8 round-trips through decodePng but other readers may
// show it as Latin-1.
Result<std::vector<uint8_t>> encodePng(const FloatImage& image, const ToneMapSettings& settings,
                                       const Attributes& text);
Status writePng(const std::filesystem::path& path, const FloatImage& image, const ToneMapSettings& settings,
                const Attributes& text);

// Raw decoded samples, row-major from the top, `channels` per pixel. Palette and sub-byte gray
// images are expanded to 8 bits (and tRNS to an alpha channel); no gamma or other conversion.
struct DecodedPng {
  int width = 0, height = 0, bits = 0, channels = 0;
  std::vector<uint16_t> samples;
  Attributes text;  // tEXt, zTXt and iTXt, before and after the image data
};
// Malformed or truncated input -> Corrupt.
Result<DecodedPng> decodePng(const std::vector<uint8_t>& bytes);

}  // namespace cumulus::image
