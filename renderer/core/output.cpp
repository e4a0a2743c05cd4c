#include "core/output.hpp"

#include "core/renderer.hpp"
#include "image/png.hpp"

namespace cumulus {

const char* toString(OutputFormat format) { return format == OutputFormat::Exr ? "exr" : "png"; }

const char* mediaType(OutputFormat format) { return format == OutputFormat::Exr ? "image/x-exr" : "image/png"; }

image::ToneMapSettings toneMapSettings(const OutputRequest& output) {
  image::ToneMapSettings tm;
  tm.exposure_ev = output.exposure_ev;
  tm.bits = output.png_bits;
  tm.dither = output.dither;
  tm.curve = output.tone_curve == "linear" ? image::ToneCurve::Linear : image::ToneCurve::Filmic;
  return tm;
}

image::ExrPixelType exrPixelType(const OutputRequest& output) {
  return output.exr_pixel == "half" ? image::ExrPixelType::Half : image::ExrPixelType::Float;
}

Result<std::vector<uint8_t>> encodeOutput(const RenderRequest& request, const image::FloatImage& image,
                                          OutputFormat format) {
  const image::Attributes attrs = outputAttributes(request);
  if (format == OutputFormat::Exr) {
    const image::ExrEnvmap envmap = request.camera.kind == "cubemap"    ? image::ExrEnvmap::Cube
                                    : request.camera.kind == "equirect" ? image::ExrEnvmap::LatLong
                                                                        : image::ExrEnvmap::None;
    return image::encodeExr(image, exrPixelType(request.output), attrs, envmap);
  }
  return image::encodePng(image, toneMapSettings(request.output), attrs);
}

}  // namespace cumulus
