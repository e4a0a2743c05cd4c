#include "image/exr.hpp"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfName.h>
#include <ImfOutputFile.h>
#include <ImfEnvmapAttribute.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>

#include <Iex.h>
#include <half.h>

#include <algorithm>
#include <thread>
#include <cstring>
#include <exception>
#include <limits>
#include <new>

#include "common/files.hpp"

namespace cumulus::image {
namespace {

// Imf::OStream over a growable byte vector. OutputFile writes the header and a placeholder
// line-offset table first and seeks back to fill the table in when it is destroyed, so this must
// support overwriting earlier bytes, not just appending.
class VectorOStream final : public Imf::OStream {
 public:
  explicit VectorOStream(std::vector<uint8_t>& out) : Imf::OStream("<memory>"), out_(out) {}

  void write(const char c[], int n) override {
    if (n < 0) throw Iex::ArgExc("negative write size");
    const uint64_t end = position_ + uint64_t(n);
    if (end > out_.size()) out_.resize(size_t(end));
    if (n > 0) std::memcpy(out_.data() + position_, c, size_t(n));
    position_ = end;
  }
  uint64_t tellp() override { return position_; }
  void seekp(uint64_t pos) override { position_ = pos; }

 private:
  std::vector<uint8_t>& out_;
  uint64_t position_ = 0;
};

// Imf::IStream over borrowed bytes. Every read is bounds-checked and throws as OpenEXR expects,
// which is what turns truncated input into an exception (and then an Error) rather than an
// out-of-bounds read.
class MemoryIStream final : public Imf::IStream {
 public:
  MemoryIStream(const uint8_t* data, size_t size) : Imf::IStream("<memory>"), data_(data), size_(size) {}

  bool read(char c[], int n) override {
    if (n < 0) throw Iex::ArgExc("negative read size");
    if (position_ > size_ || uint64_t(n) > size_ - position_)
      throw Iex::InputExc("unexpected end of EXR data");
    if (n > 0) std::memcpy(c, data_ + position_, size_t(n));
    position_ += uint64_t(n);
    // Contract: false once the last byte has been read.
    return position_ < size_;
  }
  uint64_t tellg() override { return position_; }
  // Seeking past the end is allowed (as with files); the next read throws.
  void seekg(uint64_t pos) override { position_ = pos; }

 private:
  const uint8_t* data_;
  uint64_t size_;
  uint64_t position_ = 0;
};

// Attributes with structural meaning to OpenEXR readers. A string attribute of one of these
// names would either be rejected by OpenEXR with a type error or, worse, be accepted and change
// how readers interpret the file ("type" = "deepscanline").
bool isReservedAttributeName(const std::string& name) {
  static const char* const kReserved[] = {"type", "name", "version", "chunkCount", "tiles", "maxSamplesPerPixel", "envmap"};
  return std::any_of(std::begin(kReserved), std::end(kReserved), [&](const char* r) { return name == r; });
}

// Process-wide in OpenEXR; this module is its only user in the project. Called by both encode and
// decode so that what we can write we can also read back, whichever runs first.
void installOpenExrLimits() {
  static const bool installed = [] {
    Imf::Header::setMaxImageSize(kMaxExrSide_px, kMaxExrSide_px);
    // Tiled files from other tools: a tile buffer is allocated whole, 2048^2 RGBA float = 64 MiB.
    Imf::Header::setMaxTileSize(2048, 2048);
    // Line blocks are compressed on every core; the file's bytes do not depend on it (blocks
    // are written in order).
    Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
    return true;
  }();
  (void)installed;
}

Imf::PixelType toImf(ExrPixelType type) { return type == ExrPixelType::Half ? Imf::HALF : Imf::FLOAT; }

}  // namespace

const char* toString(ExrPixelType type) {
  switch (type) {
    case ExrPixelType::Half: return "half";
    case ExrPixelType::Float: return "float";
  }
  return "unknown";
}

Result<std::vector<uint8_t>> encodeExr(const FloatImage& image, ExrPixelType type, const Attributes& attributes,
                                       ExrEnvmap envmap) {
  CUMULUS_TRY(validate(image));
  if (envmap == ExrEnvmap::Cube && image.height != 6 * image.width)
    return makeError(ErrorKind::InvalidArgument, "a cube map EXR must be w x 6w, not " + std::to_string(image.width) +
                                                     "x" + std::to_string(image.height));
  if (envmap == ExrEnvmap::LatLong && image.width != 2 * image.height)
    return makeError(ErrorKind::InvalidArgument, "a latitude-longitude EXR must be 2h x h, not " +
                                                     std::to_string(image.width) + "x" + std::to_string(image.height));
  if (image.empty())
    return makeError(ErrorKind::InvalidArgument, "cannot encode an empty image as EXR (OpenEXR needs >= 1 pixel)");
  if (image.width > kMaxExrSide_px || image.height > kMaxExrSide_px)
    return makeError(ErrorKind::InvalidArgument, "image " + std::to_string(image.width) + "x" +
                                                     std::to_string(image.height) + " exceeds the EXR limit of " +
                                                     std::to_string(kMaxExrSide_px) + " per side");
  installOpenExrLimits();

  std::vector<uint8_t> bytes;
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    // Pinned rather than taken from the process-wide default, which any other code may change:
    // the compression level decides the bytes, and identical renders must give identical files.
    header.zipCompressionLevel() = 6;
    header.lineOrder() = Imf::INCREASING_Y;  // row 0 first = top of the picture, as FloatImage

    for (const auto& [key, value] : attributes) {
      if (key.empty()) return makeError(ErrorKind::InvalidArgument, "EXR attribute name is empty");
      // Imf::Name silently truncates longer names, which would store the value under another key.
      if (key.size() > size_t(Imf::Name::MAX_LENGTH))
        return makeError(ErrorKind::InvalidArgument, "EXR attribute name longer than " +
                                                         std::to_string(Imf::Name::MAX_LENGTH) + " bytes: '" +
                                                         key.substr(0, 40) + "...'");
      if (key.find('\0') != std::string::npos)
        return makeError(ErrorKind::InvalidArgument, "EXR attribute name contains a NUL byte");
      if (header.find(key) != header.end() || isReservedAttributeName(key))
        return makeError(ErrorKind::InvalidArgument, "EXR attribute name '" + key + "' is reserved by OpenEXR");
      header.insert(key, Imf::StringAttribute(value));
    }
    if (envmap != ExrEnvmap::None)
      header.insert("envmap", Imf::EnvmapAttribute(envmap == ExrEnvmap::Cube ? Imf::ENVMAP_CUBE : Imf::ENVMAP_LATLONG));

    const Imf::PixelType fileType = toImf(type);
    const char* const kChannels[4] = {"R", "G", "B", "A"};
    for (const char* name : kChannels) header.channels().insert(name, Imf::Channel(fileType));

    // OutputFile, unlike InputFile, does not convert between pixel types: a float slice for a half
    // channel is rejected ("not compatible with the frame buffer's pixel type"). So half output
    // is converted here (Imath rounds to nearest even) and float output is written in place.
    std::vector<Imath::half> halves;
    const char* base = reinterpret_cast<const char*>(image.rgba.data());
    size_t sampleSize_bytes = sizeof(float);
    if (type == ExrPixelType::Half) {
      halves.assign(image.rgba.begin(), image.rgba.end());
      base = reinterpret_cast<const char*>(halves.data());
      sampleSize_bytes = sizeof(Imath::half);
    }
    Imf::FrameBuffer frameBuffer;
    const size_t xStride_bytes = 4 * sampleSize_bytes;
    const size_t yStride_bytes = xStride_bytes * size_t(image.width);
    for (int c = 0; c < 4; ++c)
      frameBuffer.insert(kChannels[c], Imf::Slice::Make(fileType, base + size_t(c) * sampleSize_bytes,
                                                       header.dataWindow(), xStride_bytes, yStride_bytes));

    VectorOStream stream(bytes);
    {
      // The line-offset table is written by ~OutputFile, so the file must be destroyed before
      // `bytes` is complete. ~OutputFile swallows its own errors; our stream cannot fail there.
      Imf::OutputFile file(stream, header);
      file.setFrameBuffer(frameBuffer);
      file.writePixels(image.height);
    }
  } catch (const std::bad_alloc&) {
    return makeError(ErrorKind::Internal, "out of memory encoding EXR");
  } catch (const std::exception& e) {
    // Caller mistakes are all rejected above, so anything OpenEXR throws here is our bug.
    return makeError(ErrorKind::Internal, std::string("encoding EXR: ") + e.what());
  } catch (...) {
    return makeError(ErrorKind::Internal, "encoding EXR: unknown exception");
  }
  return bytes;
}

Status writeExr(const std::filesystem::path& path, const FloatImage& image, ExrPixelType type,
                const Attributes& attributes) {
  auto bytes = encodeExr(image, type, attributes);
  if (!bytes.ok()) return bytes.error().withContext("writing EXR '" + path.string() + "'");
  Status written = writeFileAtomic(path, bytes.value());
  if (!written.ok()) return written.error().withContext("writing EXR '" + path.string() + "'");
  return {};
}

Result<FloatImage> decodeExr(const std::vector<uint8_t>& bytes, Attributes* attributesOut, ExrEnvmap* envmapOut) {
  FloatImage image;
  Attributes attributes;
  ExrEnvmap envmap = ExrEnvmap::None;
  installOpenExrLimits();
  try {
    MemoryIStream stream(bytes.data(), bytes.size());
    Imf::InputFile file(stream);
    const Imf::Header& header = file.header();

    const Imath::Box2i window = header.dataWindow();
    const int64_t width_px = int64_t(window.max.x) - int64_t(window.min.x) + 1;
    const int64_t height_px = int64_t(window.max.y) - int64_t(window.min.y) + 1;
    if (width_px <= 0 || height_px <= 0)
      return makeError(ErrorKind::Corrupt, "EXR has an empty data window");
    if (width_px > std::numeric_limits<int>::max() || height_px > std::numeric_limits<int>::max() ||
        width_px * height_px > kMaxDecodedPixels)
      return makeError(ErrorKind::Corrupt, "EXR data window " + std::to_string(width_px) + "x" +
                                               std::to_string(height_px) + " exceeds the decoder limit");

    const char* const kChannels[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
      const Imf::Channel* channel = header.channels().findChannel(kChannels[c]);
      if (channel == nullptr) {
        if (c == 3) continue;  // alpha is optional, filled with 1 below
        return makeError(ErrorKind::Unsupported, std::string("EXR has no '") + kChannels[c] + "' channel");
      }
      if (channel->xSampling != 1 || channel->ySampling != 1)
        return makeError(ErrorKind::Unsupported, std::string("EXR channel '") + kChannels[c] + "' is subsampled");
    }
    // Checked up front so a file cut off mid-pixels fails with one clear message, before we
    // allocate and decode the part that is there.
    if (!file.isComplete()) return makeError(ErrorKind::Corrupt, "EXR is truncated (missing pixel data)");

    image = FloatImage(int(width_px), int(height_px));
    Imf::FrameBuffer frameBuffer;
    const size_t xStride_bytes = 4 * sizeof(float);
    const size_t yStride_bytes = xStride_bytes * size_t(width_px);
    for (int c = 0; c < 4; ++c) {
      // OpenEXR converts half/uint to float and fills channels absent from the file with
      // fillValue: opaque alpha for RGB-only files.
      const double fill = c == 3 ? 1.0 : 0.0;
      frameBuffer.insert(kChannels[c], Imf::Slice::Make(Imf::FLOAT, image.rgba.data() + c, window, xStride_bytes,
                                                       yStride_bytes, 1, 1, fill));
    }
    file.setFrameBuffer(frameBuffer);
    file.readPixels(window.min.y, window.max.y);

    for (auto it = header.begin(); it != header.end(); ++it) {
      if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
        attributes[it.name()] = s->value();
    }
    if (const auto* e = header.findTypedAttribute<Imf::EnvmapAttribute>("envmap"))
      envmap = e->value() == Imf::ENVMAP_CUBE ? ExrEnvmap::Cube : ExrEnvmap::LatLong;
  } catch (const std::bad_alloc&) {
    return makeError(ErrorKind::Internal, "out of memory decoding EXR");
  } catch (const std::exception& e) {
    return makeError(ErrorKind::Corrupt, std::string("decoding EXR: ") + e.what());
  } catch (...) {
    return makeError(ErrorKind::Corrupt, "decoding EXR: unknown exception");
  }
  if (attributesOut != nullptr) *attributesOut = std::move(attributes);
  if (envmapOut != nullptr) *envmapOut = envmap;
  return image;
}

Result<FloatImage> readExr(const std::filesystem::path& path, Attributes* attributesOut) {
  auto bytes = readFileBytes(path);
  if (!bytes.ok()) return bytes.error().withContext("reading EXR '" + path.string() + "'");
  auto image = decodeExr(bytes.value(), attributesOut);
  if (!image.ok()) return image.error().withContext("reading EXR '" + path.string() + "'");
  return image;
}

}  // namespace cumulus::image
