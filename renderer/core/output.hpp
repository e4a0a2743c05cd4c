#pragma once
// The files a request asks for, encoded in memory from a rendered image. The CLI writes these
// bytes to disk and the HTTP service sends them, so the same request gives the same bytes in
// both: the tone-mapping settings, the EXR pixel type and the header attributes are chosen here,
// once.
#include <cstdint>
#include <string_view>
#include <vector>

#include "common/result.hpp"
#include "core/request.hpp"
#include "image/exr.hpp"
#include "image/image.hpp"
#include "image/tonemap.hpp"

namespace cumulus {

enum class OutputFormat { Exr, Png };

const char* toString(OutputFormat format);         // "exr", "png"
const char* mediaType(OutputFormat format);        // "image/x-exr", "image/png"

// PNG display transform of output.exposure_ev, tone_curve, png_bits and dither.
image::ToneMapSettings toneMapSettings(const OutputRequest& output);
// EXR channel type of output.exr_pixel.
image::ExrPixelType exrPixelType(const OutputRequest& output);

// The image as an EXR or PNG file with outputAttributes(request) in its header.
Result<std::vector<uint8_t>> encodeOutput(const RenderRequest& request, const image::FloatImage& image,
                                          OutputFormat format);

}  // namespace cumulus
