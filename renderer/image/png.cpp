#include "image/png.hpp"

#include <png.h>

#include <cassert>
#include <charconv>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "common/files.hpp"

// libpng reports errors by longjmp. longjmp over a frame with live C++ objects that have
// non-trivial destructors is undefined behaviour, so every libpng call that can fail runs inside
// a small "phase" function below whose only locals are trivial, with setjmp at its top. All C++
// objects (buffers, strings) are created by the callers, before or after a phase, never inside.
// The callbacks likewise hold no non-trivial objects when they call png_error.

namespace cumulus::image {
namespace {

// Shared by the callbacks through libpng's error/io pointers. Trivially destructible on purpose.
struct PngContext {
  std::vector<uint8_t>* output = nullptr;  // encode
  const uint8_t* input = nullptr;          // decode
  size_t inputSize = 0;
  size_t inputPosition = 0;
  char message[256] = {};
};

void onPngError(png_structp png, png_const_charp message) {
  auto* ctx = static_cast<PngContext*>(png_get_error_ptr(png));
  std::snprintf(ctx->message, sizeof ctx->message, "%s", message != nullptr ? message : "unknown libpng error");
  png_longjmp(png, 1);
}

// libpng's default prints to stderr. Warnings are about recoverable issues in third-party input
// (bad CRC in an ancillary chunk, odd iCCP profile); the decoded samples are still right.
void onPngWarning(png_structp, png_const_charp) {}

void onPngWrite(png_structp png, png_bytep data, size_t length) {
  auto* ctx = static_cast<PngContext*>(png_get_io_ptr(png));
  bool outOfMemory = false;
  try {
    ctx->output->insert(ctx->output->end(), data, data + length);
  } catch (...) {
    outOfMemory = true;
  }
  if (outOfMemory) png_error(png, "out of memory");  // after the try block: nothing to unwind
}

// Required: with a null flush callback libpng installs one that fflush()es the io pointer as if it
// were a FILE*.
void onPngFlush(png_structp) {}

void onPngRead(png_structp png, png_bytep data, size_t length) {
  auto* ctx = static_cast<PngContext*>(png_get_io_ptr(png));
  if (length > ctx->inputSize - ctx->inputPosition) png_error(png, "unexpected end of PNG data");
  std::memcpy(data, ctx->input + ctx->inputPosition, length);
  ctx->inputPosition += length;
}

struct PngWriteJob {
  png_uint_32 width_px;
  png_uint_32 height_px;
  int bits;
  png_textp text;
  int textCount;
  png_bytepp rows;
};

bool pngWritePhase(png_structp png, png_infop info, const PngWriteJob& job) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_IHDR(png, info, job.width_px, job.height_px, job.bits, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // The PNG spec asks sRGB writers to add the matching gAMA and cHRM for decoders that ignore sRGB.
  png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  if (job.textCount > 0) png_set_text(png, info, job.text, job.textCount);
  // Pinned, not left to library defaults, because they decide the output bytes. Level 2 with
  // the Paeth filter on every row: 3.8x faster than level 6 with libpng's per-row filter search
  // (1280x720: 101 vs 380 ms) for files 14 % larger; a render service sends many of them.
  png_set_compression_level(png, 2);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_PAETH);
  png_write_info(png, info);
  png_write_image(png, job.rows);
  png_write_end(png, nullptr);
  return true;
}

bool pngReadInfoPhase(png_structp png, png_infop info) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  png_set_expand(png);  // palette -> RGB, gray 1/2/4 -> 8, tRNS -> alpha
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return true;
}

bool pngReadPixelsPhase(png_structp png, png_infop info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, info);  // same info: text chunks after IDAT are merged into it
  return true;
}

class PngWriteHandle {
 public:
  explicit PngWriteHandle(PngContext* ctx) {
    png_ = png_create_write_struct(PNG_LIBPNG_VER_STRING, ctx, onPngError, onPngWarning);
    if (png_ != nullptr) info_ = png_create_info_struct(png_);
  }
  ~PngWriteHandle() { png_destroy_write_struct(&png_, info_ != nullptr ? &info_ : nullptr); }
  PngWriteHandle(const PngWriteHandle&) = delete;
  PngWriteHandle& operator=(const PngWriteHandle&) = delete;
  bool ok() const { return png_ != nullptr && info_ != nullptr; }
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

class PngReadHandle {
 public:
  explicit PngReadHandle(PngContext* ctx) {
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, ctx, onPngError, onPngWarning);
    if (png_ != nullptr) info_ = png_create_info_struct(png_);
  }
  ~PngReadHandle() { png_destroy_read_struct(&png_, info_ != nullptr ? &info_ : nullptr, nullptr); }
  PngReadHandle(const PngReadHandle&) = delete;
  PngReadHandle& operator=(const PngReadHandle&) = delete;
  bool ok() const { return png_ != nullptr && info_ != nullptr; }
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

// PNG keyword rule (ISO 15948 11.3.4.3): 1-79 bytes of printable Latin-1, no leading, trailing or
// consecutive spaces. libpng would otherwise drop or rewrite such a key with only a warning.
Status checkTextKey(const std::string& key) {
  if (key.empty() || key.size() > 79)
    return makeError(ErrorKind::InvalidArgument, "PNG text key must be 1-79 bytes: '" + key + "'");
  for (size_t i = 0; i < key.size(); ++i) {
    const auto c = static_cast<unsigned char>(key[i]);
    const bool printable = (c >= 32 && c <= 126) || c >= 161;
    if (!printable)
      return makeError(ErrorKind::InvalidArgument, "PNG text key has a non-printable byte: '" + key + "'");
    if (c == ' ' && (i == 0 || i + 1 == key.size() || key[i + 1] == ' '))
      return makeError(ErrorKind::InvalidArgument,
                       "PNG text key has leading, trailing or double spaces: '" + key + "'");
  }
  return {};
}

std::string formatDouble(double v) {
  // Shortest form that parses back to the same double; locale-independent, unlike printf.
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, result.ptr);
}

}  // namespace

Result<std::vector<uint8_t>> encodePng(const FloatImage& image, const ToneMapSettings& settings,
                                       const Attributes& text) {
  CUMULUS_TRY(validate(image));
  CUMULUS_TRY(validate(settings));
  if (image.empty()) return makeError(ErrorKind::InvalidArgument, "cannot encode an empty image as PNG");
  if (image.width > PNG_USER_WIDTH_MAX || image.height > PNG_USER_HEIGHT_MAX)
    return makeError(ErrorKind::InvalidArgument, "image " + std::to_string(image.width) + "x" +
                                                     std::to_string(image.height) + " exceeds libpng's limit of " +
                                                     std::to_string(PNG_USER_WIDTH_MAX) + " per side");

  try {
    Attributes allText = text;
    const Attributes ours = {
        {"cumulus:exposure_ev", formatDouble(settings.exposure_ev)},
        {"cumulus:tone_curve", toString(settings.curve)},
        {"cumulus:bits", std::to_string(settings.bits)},
        {"cumulus:dither", settings.dither ? "true" : "false"},
        {"cumulus:transfer", "sRGB"},
    };
    for (const auto& [key, value] : ours) {
      if (!allText.emplace(key, value).second)
        return makeError(ErrorKind::InvalidArgument, "PNG text key '" + key + "' is reserved for the encoder");
    }
    for (const auto& [key, value] : allText) {
      CUMULUS_TRY(checkTextKey(key));
      if (value.find('\0') != std::string::npos)
        return makeError(ErrorKind::InvalidArgument, "PNG text value for '" + key + "' contains a NUL byte");
    }

    // libpng takes non-const char*; it copies them in png_set_text, so pointing into the map is safe.
    std::vector<png_text> chunks;
    chunks.reserve(allText.size());
    for (auto& [key, value] : allText) {
      png_text t{};
      t.compression = PNG_TEXT_COMPRESSION_NONE;
      t.key = const_cast<char*>(key.c_str());
      t.text = const_cast<char*>(value.c_str());
      t.text_length = value.size();
      chunks.push_back(t);
    }

    CUMULUS_ASSIGN(const std::vector<uint16_t> codes, toneMapRgb(image, settings));
    const size_t bytesPerSample = settings.bits == 16 ? 2 : 1;
    const size_t rowStride_bytes = size_t(image.width) * 3 * bytesPerSample;
    std::vector<uint8_t> pixels(rowStride_bytes * size_t(image.height));
    if (bytesPerSample == 1) {
      for (size_t i = 0; i < codes.size(); ++i) pixels[i] = uint8_t(codes[i]);
    } else {
      for (size_t i = 0; i < codes.size(); ++i) {  // PNG stores 16-bit samples big-endian
        pixels[2 * i] = uint8_t(codes[i] >> 8);
        pixels[2 * i + 1] = uint8_t(codes[i] & 0xff);
      }
    }
    std::vector<png_bytep> rows(size_t(image.height));
    for (size_t y = 0; y < rows.size(); ++y) rows[y] = pixels.data() + y * rowStride_bytes;

    std::vector<uint8_t> out;
    out.reserve(pixels.size() / 2 + 1024);
    PngContext ctx;
    ctx.output = &out;
    PngWriteHandle handle(&ctx);
    if (!handle.ok()) return makeError(ErrorKind::Internal, "cannot create libpng write structs");
    png_set_write_fn(handle.png(), &ctx, onPngWrite, onPngFlush);

    const PngWriteJob job{png_uint_32(image.width), png_uint_32(image.height), settings.bits, chunks.data(),
                          int(chunks.size()), rows.data()};
    if (!pngWritePhase(handle.png(), handle.info(), job))
      return makeError(ErrorKind::Internal, std::string("encoding PNG: ") + ctx.message);
    return out;
  } catch (const std::bad_alloc&) {
    return makeError(ErrorKind::Internal, "out of memory encoding PNG");
  } catch (const std::exception& e) {  // nothing else is expected; never let it escape
    return makeError(ErrorKind::Internal, std::string("encoding PNG: ") + e.what());
  }
}

Status writePng(const std::filesystem::path& path, const FloatImage& image, const ToneMapSettings& settings,
                const Attributes& text) {
  auto bytes = encodePng(image, settings, text);
  if (!bytes.ok()) return bytes.error().withContext("writing PNG '" + path.string() + "'");
  Status written = writeFileAtomic(path, bytes.value());
  if (!written.ok()) return written.error().withContext("writing PNG '" + path.string() + "'");
  return {};
}

Result<DecodedPng> decodePng(const std::vector<uint8_t>& bytes) {
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
    return makeError(ErrorKind::Corrupt, "not a PNG (bad signature)");
  try {
    PngContext ctx;
    ctx.input = bytes.data();
    ctx.inputSize = bytes.size();
    PngReadHandle handle(&ctx);
    if (!handle.ok()) return makeError(ErrorKind::Internal, "cannot create libpng read structs");
    png_set_read_fn(handle.png(), &ctx, onPngRead);

    if (!pngReadInfoPhase(handle.png(), handle.info()))
      return makeError(ErrorKind::Corrupt, std::string("decoding PNG: ") + ctx.message);

    DecodedPng decoded;
    decoded.width = int(png_get_image_width(handle.png(), handle.info()));
    decoded.height = int(png_get_image_height(handle.png(), handle.info()));
    decoded.bits = png_get_bit_depth(handle.png(), handle.info());
    decoded.channels = png_get_channels(handle.png(), handle.info());
    // libpng already caps each side at 10^6; this caps the product before we allocate for it.
    if (int64_t(decoded.width) * int64_t(decoded.height) > kMaxDecodedPixels)
      return makeError(ErrorKind::Corrupt, "PNG " + std::to_string(decoded.width) + "x" +
                                               std::to_string(decoded.height) + " exceeds the decoder limit");
    const size_t rowStride_bytes = png_get_rowbytes(handle.png(), handle.info());
    const size_t samplesPerRow = size_t(decoded.width) * size_t(decoded.channels);
    const size_t bytesPerSample = decoded.bits == 16 ? 2 : 1;
    if (decoded.bits < 8 || rowStride_bytes != samplesPerRow * bytesPerSample)
      return makeError(ErrorKind::Internal, "unexpected PNG row layout after expansion");

    std::vector<uint8_t> pixels(rowStride_bytes * size_t(decoded.height));
    std::vector<png_bytep> rows(size_t(decoded.height));
    for (size_t y = 0; y < rows.size(); ++y) rows[y] = pixels.data() + y * rowStride_bytes;
    if (!pngReadPixelsPhase(handle.png(), handle.info(), rows.data()))
      return makeError(ErrorKind::Corrupt, std::string("decoding PNG: ") + ctx.message);

    decoded.samples.resize(samplesPerRow * size_t(decoded.height));
    if (bytesPerSample == 1) {
      for (size_t i = 0; i < decoded.samples.size(); ++i) decoded.samples[i] = pixels[i];
    } else {
      for (size_t i = 0; i < decoded.samples.size(); ++i)
        decoded.samples[i] = uint16_t((uint16_t(pixels[2 * i]) << 8) | pixels[2 * i + 1]);
    }

    png_textp chunks = nullptr;
    const int count = png_get_text(handle.png(), handle.info(), &chunks, nullptr);
    for (int i = 0; i < count; ++i) {
      if (chunks[i].key == nullptr) continue;
      decoded.text[chunks[i].key] = chunks[i].text != nullptr ? chunks[i].text : "";
    }
    return decoded;
  } catch (const std::bad_alloc&) {
    return makeError(ErrorKind::Internal, "out of memory decoding PNG");
  } catch (const std::exception& e) {
    return makeError(ErrorKind::Internal, std::string("decoding PNG: ") + e.what());
  }
}

}  // namespace cumulus::image
