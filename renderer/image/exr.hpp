#pragma once
// OpenEXR encode/decode of FloatImage, entirely in memory so files are written atomically and
// service responses never touch the disk. No OpenEXR type or exception crosses this interface.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "common/result.hpp"
#include "image/image.hpp"

namespace cumulus::image {

enum class ExrPixelType { Half, Float };
// OpenEXR's "envmap" header attribute (Imf::EnvmapAttribute): marks an environment map's layout.
enum class ExrEnvmap { None, LatLong, Cube };

// Largest width or height either direction accepts. OpenEXR sizes its line-offset table and
// decompression buffers from the header before a single pixel is read, so without a per-side cap
// a damaged header can make it allocate gigabytes; this is installed as OpenEXR's process-wide
// limit (Imf::Header::setMaxImageSize) on first use of this module. kMaxDecodedPixels still
// bounds the total.
inline constexpr int kMaxExrSide_px = 1 << 16;

const char* toString(ExrPixelType type);

// Scanline EXR, ZIP compression, channels R,G,B,A in the requested pixel type; each attribute is
// stored as an Imf::StringAttribute under its key. Keys that are empty, longer than 255 bytes,
// contain NUL, or clash with attributes OpenEXR writes or interprets (channels, compression,
// dataWindow, type, chunkCount, ...) -> InvalidArgument.
// Half: values beyond +-65504 become +-infinity, as in any half EXR. Empty images and sides above
// kMaxExrSide_px -> InvalidArgument.
// `envmap` other than None adds the "envmap" attribute (a cube map must be w x 6w, a
// latitude-longitude map 2h x h, else InvalidArgument).
Result<std::vector<uint8_t>> encodeExr(const FloatImage& image, ExrPixelType type, const Attributes& attributes,
                                       ExrEnvmap envmap = ExrEnvmap::None);

// encodeExr, then writeFileAtomic: a reader never sees a partial file.
Status writeExr(const std::filesystem::path& path, const FloatImage& image, ExrPixelType type,
                const Attributes& attributes);

// Reads half, float (or uint) R,G,B and optional A (1 when missing) from any single-part flat
// EXR, scanline or tiled; the image is the data window, wherever its origin (the display window
// is ignored). Every string attribute in the header is returned in *attributesOut (attributes of
// other types are skipped); *attributesOut is left untouched on error.
// Malformed, truncated or unreadable input (deep files included) -> Corrupt; a readable EXR this
// type cannot hold (no R, G or B channel, subsampled channels) -> Unsupported.
// *envmapOut, when given, receives the file's "envmap" attribute (None without one).
Result<FloatImage> decodeExr(const std::vector<uint8_t>& bytes, Attributes* attributesOut = nullptr,
                             ExrEnvmap* envmapOut = nullptr);
Result<FloatImage> readExr(const std::filesystem::path& path, Attributes* attributesOut = nullptr);

}  // namespace cumulus::image
