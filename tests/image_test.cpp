// Tests for renderer/image: EXR and PNG codecs, tone mapping, comparison metrics.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "common/files.hpp"
#include "image/exr.hpp"
#include "image/image.hpp"
#include "image/metrics.hpp"
#include "image/png.hpp"
#include "image/tonemap.hpp"

namespace cumulus::image {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards, so tests can check exactly which files exist.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
#ifdef CUMULUS_TEST_OUT_DIR
    const fs::path root = CUMULUS_TEST_OUT_DIR;
#else
    const fs::path root = fs::temp_directory_path();
#endif
    path_ = root / ("image_test." + std::string(info->test_suite_name()) + "." + info->name() + "." +
                    std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  fs::path path_;
};

// Deterministic test pattern with a wide range of values (negative, tiny, large) and an alpha
// that differs from 1, sized to span several 16-line ZIP blocks with an odd width.
FloatImage makePattern(int width = 37, int height = 41) {
  FloatImage image(width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      float* p = image.pixel(x, y);
      const float t = float(x * 7 + y * 13);
      p[0] = std::sin(t * 0.1f) * 3.0f;                 // negative and positive
      p[1] = std::exp2(float((x + y) % 36) - 20.0f);    // 1e-6 .. 3.3e4: half-subnormal to near half max
      p[2] = float(x) / float(width) + 1e-4f * float(y);
      p[3] = float(y) / float(height);
    }
  }
  return image;
}

uint32_t loadBigEndian32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

// Chunk types of a PNG in file order (the codec's own decoder hides which chunks exist).
std::vector<std::string> pngChunkTypes(const std::vector<uint8_t>& png) {
  std::vector<std::string> types;
  size_t pos = 8;
  while (pos + 12 <= png.size()) {
    const uint32_t length = loadBigEndian32(png.data() + pos);
    types.emplace_back(reinterpret_cast<const char*>(png.data() + pos + 4), 4);
    pos += 12 + size_t(length);
  }
  return types;
}

// Half-float RGB-only scanline EXR (no compression, no alpha), data window (-1,5)-(1,6), one string
// attribute owner="fixture"; pixel (x,y) channel c = (1 + x + 3y)(c + 1)/4. Written once with
// OpenEXR 3.1.5's C++ API; embedded because the tests must exercise what other writers produce
// (no alpha, a data window not at the origin) without linking OpenEXR themselves.
const std::vector<uint8_t> kRgbHalfFixtureExr = {
    0x76, 0x2f, 0x31, 0x01, 0x02, 0x00, 0x00, 0x00, 0x63, 0x68, 0x61, 0x6e, 0x6e, 0x65, 0x6c, 0x73,
    0x00, 0x63, 0x68, 0x6c, 0x69, 0x73, 0x74, 0x00, 0x37, 0x00, 0x00, 0x00, 0x42, 0x00, 0x01, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x47, 0x00,
    0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00,
    0x52, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00,
    0x00, 0x00, 0x00, 0x63, 0x6f, 0x6d, 0x70, 0x72, 0x65, 0x73, 0x73, 0x69, 0x6f, 0x6e, 0x00, 0x63,
    0x6f, 0x6d, 0x70, 0x72, 0x65, 0x73, 0x73, 0x69, 0x6f, 0x6e, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00,
    0x64, 0x61, 0x74, 0x61, 0x57, 0x69, 0x6e, 0x64, 0x6f, 0x77, 0x00, 0x62, 0x6f, 0x78, 0x32, 0x69,
    0x00, 0x10, 0x00, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff, 0x05, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00,
    0x00, 0x06, 0x00, 0x00, 0x00, 0x64, 0x69, 0x73, 0x70, 0x6c, 0x61, 0x79, 0x57, 0x69, 0x6e, 0x64,
    0x6f, 0x77, 0x00, 0x62, 0x6f, 0x78, 0x32, 0x69, 0x00, 0x10, 0x00, 0x00, 0x00, 0xff, 0xff, 0xff,
    0xff, 0x05, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x6c, 0x69, 0x6e,
    0x65, 0x4f, 0x72, 0x64, 0x65, 0x72, 0x00, 0x6c, 0x69, 0x6e, 0x65, 0x4f, 0x72, 0x64, 0x65, 0x72,
    0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x6f, 0x77, 0x6e, 0x65, 0x72, 0x00, 0x73, 0x74, 0x72, 0x69,
    0x6e, 0x67, 0x00, 0x07, 0x00, 0x00, 0x00, 0x66, 0x69, 0x78, 0x74, 0x75, 0x72, 0x65, 0x70, 0x69,
    0x78, 0x65, 0x6c, 0x41, 0x73, 0x70, 0x65, 0x63, 0x74, 0x52, 0x61, 0x74, 0x69, 0x6f, 0x00, 0x66,
    0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3f, 0x73, 0x63, 0x72,
    0x65, 0x65, 0x6e, 0x57, 0x69, 0x6e, 0x64, 0x6f, 0x77, 0x43, 0x65, 0x6e, 0x74, 0x65, 0x72, 0x00,
    0x76, 0x32, 0x66, 0x00, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x73, 0x63, 0x72, 0x65, 0x65, 0x6e, 0x57, 0x69, 0x6e, 0x64, 0x6f, 0x77, 0x57, 0x69, 0x64, 0x74,
    0x68, 0x00, 0x66, 0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3f,
    0x00, 0x61, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x7b, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x05, 0x00, 0x00, 0x00, 0x12, 0x00, 0x00, 0x00, 0x00, 0x3a, 0x00, 0x3e, 0x80, 0x40, 0x00,
    0x38, 0x00, 0x3c, 0x00, 0x3e, 0x00, 0x34, 0x00, 0x38, 0x00, 0x3a, 0x06, 0x00, 0x00, 0x00, 0x12,
    0x00, 0x00, 0x00, 0x00, 0x42, 0x80, 0x43, 0x80, 0x44, 0x00, 0x40, 0x00, 0x41, 0x00, 0x42, 0x00,
    0x3c, 0x00, 0x3d, 0x00, 0x3e,
};
// Offset of the "G" channel name in the fixture's channel list.
constexpr size_t kFixtureGreenNameOffset = 46;

// ---------------------------------------------------------------------------------------------
// FloatImage

TEST(FloatImage, ConstructionIsZeroFilledAndRowMajorFromTop) {
  FloatImage image(3, 2);
  ASSERT_EQ(image.rgba.size(), 3u * 2u * 4u);
  for (float v : image.rgba) EXPECT_EQ(v, 0.0f);
  image.pixel(2, 1)[3] = 5.0f;
  EXPECT_EQ(image.rgba[(1 * 3 + 2) * 4 + 3], 5.0f);
  const FloatImage& constImage = image;
  EXPECT_EQ(constImage.pixel(2, 1)[3], 5.0f);
  EXPECT_TRUE(validate(image).ok());
  image.rgba.pop_back();
  EXPECT_EQ(validate(image).error().kind, ErrorKind::InvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// EXR

TEST(Exr, FloatRoundTripIsExact) {
  const FloatImage image = makePattern();
  auto bytes = encodeExr(image, ExrPixelType::Float, {});
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto decoded = decodeExr(bytes.value());
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded->width, image.width);
  EXPECT_EQ(decoded->height, image.height);
  ASSERT_EQ(decoded->rgba.size(), image.rgba.size());
  // Bitwise, so -0.0 vs 0.0 or a rounding of the last ulp would fail too.
  EXPECT_EQ(std::memcmp(decoded->rgba.data(), image.rgba.data(), image.rgba.size() * sizeof(float)), 0);
}

TEST(Exr, HalfRoundTripWithinHalfPrecision) {
  const FloatImage image = makePattern();
  auto bytes = encodeExr(image, ExrPixelType::Half, {});
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto floatBytes = encodeExr(image, ExrPixelType::Float, {});
  ASSERT_TRUE(floatBytes.ok());
  EXPECT_LT(bytes->size(), floatBytes->size());  // really stored as half
  auto decoded = decodeExr(bytes.value());
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  ASSERT_EQ(decoded->rgba.size(), image.rgba.size());
  for (size_t i = 0; i < image.rgba.size(); ++i) {
    const double expected = image.rgba[i], actual = decoded->rgba[i];
    // Half has an 11-bit significand (relative rounding error <= 2^-11 ~ 4.9e-4) for normal
    // values; below 2^-14 it is subnormal with an absolute step of 2^-24.
    EXPECT_NEAR(actual, expected, std::max(1e-3 * std::abs(expected), std::ldexp(1.0, -24))) << "sample " << i;
  }
}

TEST(Exr, AttributesRoundTrip) {
  const Attributes attributes = {
      {"cumulus:request", R"({"sun_elevation_deg": 12.5})"},
      {"empty", ""},
      {"utf8", "Zürich \xe2\x98\x81"},
      {"with_nul", std::string("a\0b", 3)},
      {std::string(100, 'k'), "long names need OpenEXR's long-name flag"},
      {"owner", "cumulus"},  // a standard OpenEXR attribute name that is itself a string
  };
  auto bytes = encodeExr(makePattern(5, 4), ExrPixelType::Half, attributes);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  Attributes decoded = {{"stale", "must be replaced"}};
  auto image = decodeExr(bytes.value(), &decoded);
  ASSERT_TRUE(image.ok()) << image.error().message;
  // Exactly ours: this also shows OpenEXR added no string attribute of its own (no capDate etc.).
  EXPECT_EQ(decoded, attributes);
}

TEST(Exr, ReservedOrInvalidAttributeNamesAreRejected) {
  const FloatImage image = makePattern(2, 2);
  for (const std::string key : {"channels", "compression", "dataWindow", "lineOrder", "type", "chunkCount", ""}) {
    auto bytes = encodeExr(image, ExrPixelType::Float, {{key, "x"}});
    ASSERT_FALSE(bytes.ok()) << "key '" << key << "'";
    EXPECT_EQ(bytes.error().kind, ErrorKind::InvalidArgument);
  }
  // Imf::Name would silently truncate this to 255 bytes.
  auto tooLong = encodeExr(image, ExrPixelType::Float, {{std::string(256, 'k'), "x"}});
  ASSERT_FALSE(tooLong.ok());
  EXPECT_EQ(tooLong.error().kind, ErrorKind::InvalidArgument);
  EXPECT_TRUE(encodeExr(image, ExrPixelType::Float, {{std::string(255, 'k'), "x"}}).ok());
}

TEST(Exr, EmptyOrMalformedImageIsRejected) {
  auto empty = encodeExr(FloatImage(), ExrPixelType::Float, {});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().kind, ErrorKind::InvalidArgument);
  FloatImage broken(4, 4);
  broken.rgba.resize(10);
  auto mismatched = encodeExr(broken, ExrPixelType::Half, {});
  ASSERT_FALSE(mismatched.ok());
  EXPECT_EQ(mismatched.error().kind, ErrorKind::InvalidArgument);
}

TEST(Exr, DecodesRgbOnlyHalfFileWithOffsetDataWindow) {
  Attributes attributes;
  auto image = decodeExr(kRgbHalfFixtureExr, &attributes);
  ASSERT_TRUE(image.ok()) << image.error().message;
  ASSERT_EQ(image->width, 3);
  ASSERT_EQ(image->height, 2);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) {
      const float* p = image->pixel(x, y);
      for (int c = 0; c < 3; ++c) EXPECT_EQ(p[c], float((1 + x + 3 * y) * (c + 1)) / 4.0f) << x << "," << y;
      EXPECT_EQ(p[3], 1.0f);  // no alpha channel in the file -> opaque
    }
  }
  EXPECT_EQ(attributes, (Attributes{{"owner", "fixture"}}));
}

TEST(Exr, MissingColourChannelIsUnsupported) {
  std::vector<uint8_t> bytes = kRgbHalfFixtureExr;
  ASSERT_EQ(bytes[kFixtureGreenNameOffset], 'G');
  bytes[kFixtureGreenNameOffset] = 'Y';  // now channels B, R, Y: a readable file without G
  Attributes attributes = {{"untouched", "yes"}};
  auto image = decodeExr(bytes, &attributes);
  ASSERT_FALSE(image.ok());
  EXPECT_EQ(image.error().kind, ErrorKind::Unsupported);
  EXPECT_EQ(attributes, (Attributes{{"untouched", "yes"}}));
}

TEST(Exr, GarbageAndTruncatedInputIsAnError) {
  const std::vector<std::vector<uint8_t>> garbage = {
      {},
      {0x76, 0x2f, 0x31, 0x01},                          // magic only
      {0x76, 0x2f, 0x31, 0x01, 0x02, 0x00, 0x00, 0x00},  // magic + version, no header
      std::vector<uint8_t>(4096, 0xab),
  };
  for (const auto& bytes : garbage) {
    auto image = decodeExr(bytes);
    ASSERT_FALSE(image.ok()) << bytes.size() << " bytes";
    EXPECT_EQ(image.error().kind, ErrorKind::Corrupt);
    EXPECT_FALSE(image.error().message.empty());
  }

  for (ExrPixelType type : {ExrPixelType::Half, ExrPixelType::Float}) {
    auto encoded = encodeExr(makePattern(9, 40), type, {{"k", "v"}});
    ASSERT_TRUE(encoded.ok());
    const std::vector<uint8_t>& full = encoded.value();
    for (size_t cut = 0; cut < full.size(); cut += 1 + cut / 16) {
      std::vector<uint8_t> truncated(full.begin(), full.begin() + std::ptrdiff_t(cut));
      auto image = decodeExr(truncated);
      EXPECT_FALSE(image.ok()) << "cut at " << cut << " of " << full.size();
    }
  }
}

TEST(Exr, CorruptedBytesNeverCrash) {
  for (ExrPixelType type : {ExrPixelType::Half, ExrPixelType::Float}) {
    auto encoded = encodeExr(makePattern(6, 40), type, {{"k", "v"}});
    ASSERT_TRUE(encoded.ok());
    // Every byte, header included, with two patterns; any result is fine as long as decoding
    // returns (run under ASan/UBSan, "returns" also means "no memory error").
    int failures = 0;
    for (size_t i = 0; i < encoded->size(); ++i) {
      for (uint8_t pattern : {uint8_t(0xff), uint8_t(0x01)}) {
        std::vector<uint8_t> bytes = encoded.value();
        bytes[i] ^= pattern;
        if (!decodeExr(bytes).ok()) ++failures;
      }
    }
    EXPECT_GT(failures, 0);
  }
}

TEST(Exr, IdenticalEncodesAreByteIdentical) {
  const Attributes attributes = {{"b", "2"}, {"a", "1"}};
  auto first = encodeExr(makePattern(), ExrPixelType::Half, attributes);
  auto second = encodeExr(makePattern(), ExrPixelType::Half, attributes);
  ASSERT_TRUE(first.ok() && second.ok());
  EXPECT_EQ(first.value(), second.value());
  auto thirdF = encodeExr(makePattern(), ExrPixelType::Float, attributes);
  auto fourthF = encodeExr(makePattern(), ExrPixelType::Float, attributes);
  ASSERT_TRUE(thirdF.ok() && fourthF.ok());
  EXPECT_EQ(thirdF.value(), fourthF.value());
}

TEST(Exr, WriteCreatesParentDirectoriesAndLeavesNoTempFiles) {
  TempDir dir;
  const fs::path path = dir.path() / "a" / "b" / "sky.exr";
  const FloatImage image = makePattern();
  const Attributes attributes = {{"k", "v"}};
  Status written = writeExr(path, image, ExrPixelType::Float, attributes);
  ASSERT_TRUE(written.ok()) << written.error().message;
  Attributes readAttributes;
  auto read = readExr(path, &readAttributes);
  ASSERT_TRUE(read.ok()) << read.error().message;
  EXPECT_EQ(read->rgba, image.rgba);
  EXPECT_EQ(readAttributes, attributes);

  // The file holds exactly what encodeExr returns, and the rename left nothing else behind.
  auto fileBytes = readFileBytes(path);
  ASSERT_TRUE(fileBytes.ok());
  EXPECT_EQ(fileBytes.value(), encodeExr(image, ExrPixelType::Float, attributes).value());
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path.parent_path())) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"sky.exr"});
}

TEST(Exr, WriteUnderARegularFileFailsWithoutLeavingATempFile) {
  TempDir dir;
  const fs::path blocker = dir.path() / "not_a_dir";
  { std::ofstream(blocker) << "x"; }
  Status written = writeExr(blocker / "sky.exr", makePattern(4, 4), ExrPixelType::Half, {});
  ASSERT_FALSE(written.ok());
  EXPECT_EQ(written.error().kind, ErrorKind::Io);
  EXPECT_NE(written.error().message.find("sky.exr"), std::string::npos) << written.error().message;
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"not_a_dir"});
  EXPECT_TRUE(fs::is_regular_file(blocker));
}

TEST(Exr, WriteRejectsInvalidImageWithoutCreatingTheFile) {
  TempDir dir;
  const fs::path path = dir.path() / "sky.exr";
  Status written = writeExr(path, FloatImage(), ExrPixelType::Half, {});
  ASSERT_FALSE(written.ok());
  EXPECT_EQ(written.error().kind, ErrorKind::InvalidArgument);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(Exr, ReadMissingFileIsAnError) {
  TempDir dir;
  auto image = readExr(dir.path() / "missing.exr");
  ASSERT_FALSE(image.ok());
  EXPECT_NE(image.error().message.find("missing.exr"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Tone mapping

TEST(ToneMap, SrgbEncodeKnownPoints) {
  EXPECT_EQ(srgbEncode(0.0), 0.0);
  EXPECT_EQ(srgbEncode(1.0), 1.0);
  EXPECT_EQ(srgbEncode(-0.5), 0.0);
  EXPECT_EQ(srgbEncode(2.0), 1.0);
  EXPECT_EQ(srgbEncode(std::nan("")), 0.0);
  EXPECT_NEAR(srgbEncode(0.001), 0.01292, 1e-12);            // linear segment
  EXPECT_NEAR(srgbEncode(0.18), 0.46135612950044164, 1e-12);  // 18% grey
  EXPECT_NEAR(srgbEncode(0.5), 0.7353569830524495, 1e-12);
  // The two pieces meet at 0.0031308 (to the precision of the published constants).
  const double knee = 0.0031308;
  const double linearPiece = 12.92 * knee;
  const double powerPiece = 1.055 * std::pow(knee, 1.0 / 2.4) - 0.055;
  EXPECT_NEAR(linearPiece, powerPiece, 1e-7);
  EXPECT_NEAR(srgbEncode(std::nextafter(knee, 0.0)), srgbEncode(std::nextafter(knee, 1.0)), 1e-7);
  EXPECT_DOUBLE_EQ(srgbEncode(knee), linearPiece);
}

TEST(ToneMap, SrgbDecodeInvertsEncode) {
  for (int i = 0; i <= 10000; ++i) {
    const double linear = std::pow(double(i) / 10000.0, 3.0);  // dense near 0, across the knee
    EXPECT_NEAR(srgbDecode(srgbEncode(linear)), linear, 1e-12 + 1e-12 * linear) << linear;
  }
  EXPECT_EQ(srgbDecode(0.0), 0.0);
  EXPECT_EQ(srgbDecode(1.0), 1.0);
}

TEST(ToneMap, FilmicIsMonotonicAndInUnitRange) {
  EXPECT_EQ(applyToneCurve(ToneCurve::Filmic, 0.0), 0.0);
  EXPECT_NEAR(applyToneCurve(ToneCurve::Filmic, 1.0), 2.54 / 3.16, 1e-15);
  EXPECT_EQ(applyToneCurve(ToneCurve::Filmic, 100.0), 1.0);
  EXPECT_EQ(applyToneCurve(ToneCurve::Filmic, std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_EQ(applyToneCurve(ToneCurve::Filmic, -1.0), 0.0);
  EXPECT_EQ(applyToneCurve(ToneCurve::Filmic, std::nan("")), 0.0);
  double previous = 0.0;
  for (int i = 0; i <= 20000; ++i) {
    const double x = std::exp2(-20.0 + double(i) * 0.002);  // 1e-6 .. 1e6
    const double y = applyToneCurve(ToneCurve::Filmic, x);
    ASSERT_GE(y, 0.0);
    ASSERT_LE(y, 1.0);
    ASSERT_GE(y, previous) << "x=" << x;
    previous = y;
  }
  EXPECT_EQ(previous, 1.0);
}

TEST(ToneMap, LinearCurveClamps) {
  EXPECT_EQ(applyToneCurve(ToneCurve::Linear, 0.25), 0.25);
  EXPECT_EQ(applyToneCurve(ToneCurve::Linear, 1.5), 1.0);
  EXPECT_EQ(applyToneCurve(ToneCurve::Linear, -0.5), 0.0);
  EXPECT_EQ(applyToneCurve(ToneCurve::Linear, std::nan("")), 0.0);
}

TEST(ToneMap, QuantizeRoundsAndKeepsEndpointsExact) {
  EXPECT_EQ(quantize(0.0, 8, false, 0, 0, 0), 0u);
  EXPECT_EQ(quantize(1.0, 8, false, 0, 0, 0), 255u);
  EXPECT_EQ(quantize(0.5, 8, false, 0, 0, 0), 128u);  // 127.5 rounds up
  EXPECT_EQ(quantize(100.0 / 255.0, 8, false, 0, 0, 0), 100u);
  EXPECT_EQ(quantize(1.0, 16, false, 0, 0, 0), 65535u);
  EXPECT_EQ(quantize(std::nan(""), 16, true, 0, 0, 0), 0u);
  for (uint32_t x = 0; x < 64; ++x) {
    for (uint32_t c = 0; c < 3; ++c) {
      EXPECT_EQ(quantize(0.0, 8, true, x, 7, c), 0u);  // black stays black under dither
      EXPECT_EQ(quantize(1.0, 8, true, x, 7, c), 255u);
      EXPECT_EQ(quantize(1.5, 16, true, x, 7, c), 65535u);
      // TPDF of +-1 LSB plus rounding: never more than 1.5 LSB from the exact value.
      const double exact = 0.4 * 255.0;
      EXPECT_LE(std::abs(double(quantize(0.4, 8, true, x, 7, c)) - exact), 1.5);
    }
  }
}

TEST(ToneMap, DitherIsDeterministicUnbiasedAndNotANoOp) {
  const double exact = 100.3;  // in LSBs, between codes so dither has work to do
  const double encoded = exact / 255.0;
  const uint32_t undithered = quantize(encoded, 8, false, 0, 0, 0);
  ASSERT_EQ(undithered, 100u);
  double sum = 0.0;
  int changed = 0, count = 0;
  for (uint32_t y = 0; y < 128; ++y) {
    for (uint32_t x = 0; x < 128; ++x) {
      for (uint32_t c = 0; c < 3; ++c) {
        const uint32_t code = quantize(encoded, 8, true, x, y, c);
        ASSERT_EQ(code, quantize(encoded, 8, true, x, y, c));  // a pure function
        sum += code;
        changed += code != undithered;
        ++count;
      }
    }
  }
  const double mean = sum / count;
  EXPECT_LE(std::abs(mean - undithered), 0.5);
  EXPECT_NEAR(mean, exact, 0.02);  // TPDF dither is unbiased: the mean is the exact value
  EXPECT_GT(changed, count / 10);
}

TEST(ToneMap, ExposureScalesBeforeTheCurve) {
  ToneMapSettings settings;
  settings.curve = ToneCurve::Linear;
  settings.dither = false;
  settings.exposure_ev = 2.0;
  EXPECT_EQ(toneMapValue(0.25, settings, 0, 0, 0), 255u);
  EXPECT_EQ(toneMapValue(srgbDecode(100.0 / 255.0) / 4.0, settings, 0, 0, 0), 100u);
  settings.exposure_ev = -1.0;
  EXPECT_EQ(toneMapValue(2.0 * srgbDecode(200.0 / 255.0), settings, 0, 0, 0), 200u);
  EXPECT_DOUBLE_EQ(exposureScale(3.0), 8.0);
}

TEST(ToneMap, CurveNamesAndSettingsValidation) {
  for (ToneCurve curve : {ToneCurve::Filmic, ToneCurve::Linear}) {
    auto parsed = parseToneCurve(toString(curve));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(parsed.value(), curve);
  }
  EXPECT_STREQ(toString(ToneCurve::Filmic), "filmic");
  EXPECT_EQ(parseToneCurve("aces").error().kind, ErrorKind::InvalidArgument);

  ToneMapSettings settings;
  EXPECT_TRUE(validate(settings).ok());
  settings.bits = 16;
  EXPECT_TRUE(validate(settings).ok());
  settings.bits = 12;
  EXPECT_EQ(validate(settings).error().kind, ErrorKind::InvalidArgument);
  settings.bits = 8;
  settings.exposure_ev = std::nan("");
  EXPECT_EQ(validate(settings).error().kind, ErrorKind::InvalidArgument);
  settings.exposure_ev = 65.0;
  EXPECT_EQ(validate(settings).error().kind, ErrorKind::InvalidArgument);
  settings.exposure_ev = -64.0;
  EXPECT_TRUE(validate(settings).ok());
}

// ---------------------------------------------------------------------------------------------
// PNG

// One row of known values: each entry is a linear value and the code it must map to.
struct KnownValue {
  double linear;
  uint16_t code;
};

FloatImage imageFromRow(const std::vector<KnownValue>& values) {
  // Two rows, with the second reversed, so row order and x order are both checked.
  FloatImage image(int(values.size()), 2);
  for (size_t i = 0; i < values.size(); ++i) {
    float* top = image.pixel(int(i), 0);
    float* bottom = image.pixel(int(values.size() - 1 - i), 1);
    for (int c = 0; c < 3; ++c) top[c] = bottom[c] = float(values[i].linear);
    top[3] = bottom[3] = 0.5f;  // alpha is dropped, whatever it is
  }
  // Distinct channels in one pixel, so channel order is checked too.
  image.pixel(0, 0)[0] = 0.0f;
  image.pixel(0, 0)[1] = 1000.0f;  // white under both curves
  image.pixel(0, 0)[2] = 0.0f;
  return image;
}

void expectCodes(const DecodedPng& png, const std::vector<KnownValue>& values) {
  ASSERT_EQ(png.width, int(values.size()));
  ASSERT_EQ(png.height, 2);
  ASSERT_EQ(png.channels, 3);
  ASSERT_EQ(png.samples.size(), values.size() * 2 * 3);
  const uint16_t maxCode = uint16_t((1u << png.bits) - 1);
  EXPECT_EQ(png.samples[0], 0);
  EXPECT_EQ(png.samples[1], maxCode);
  EXPECT_EQ(png.samples[2], 0);
  for (size_t i = 1; i < values.size(); ++i)
    for (size_t c = 0; c < 3; ++c) EXPECT_EQ(png.samples[i * 3 + c], values[i].code) << "value " << values[i].linear;
  for (size_t i = 0; i + 1 < values.size(); ++i) {
    const size_t x = values.size() - 1 - i;
    for (size_t c = 0; c < 3; ++c)
      EXPECT_EQ(png.samples[(values.size() + x) * 3 + c], values[i].code) << "bottom row, value " << values[i].linear;
  }
}

TEST(Png, EightBitKnownCodes) {
  const std::vector<KnownValue> linear = {
      {0.0, 0},  // placeholder for the pixel with distinct channels
      {0.0, 0},
      {1.0, 255},
      {7.0, 255},
      {srgbDecode(128.0 / 255.0), 128},  // exact code centres survive the float image
      {srgbDecode(1.0 / 255.0), 1},
      {srgbDecode(254.0 / 255.0), 254},
      {srgbDecode(77.0 / 255.0), 77},
  };
  ToneMapSettings settings;
  settings.curve = ToneCurve::Linear;
  settings.dither = false;
  auto bytes = encodePng(imageFromRow(linear), settings, {});
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto png = decodePng(bytes.value());
  ASSERT_TRUE(png.ok()) << png.error().message;
  EXPECT_EQ(png->bits, 8);
  expectCodes(png.value(), linear);

  const std::vector<KnownValue> filmic = {
      {0.0, 0}, {0.0, 0}, {100.0, 255}, {1e6, 255},
      {1.0, uint16_t(std::floor(srgbEncode(2.54 / 3.16) * 255.0 + 0.5))},
  };
  settings.curve = ToneCurve::Filmic;
  auto filmicBytes = encodePng(imageFromRow(filmic), settings, {});
  ASSERT_TRUE(filmicBytes.ok());
  auto filmicPng = decodePng(filmicBytes.value());
  ASSERT_TRUE(filmicPng.ok());
  expectCodes(filmicPng.value(), filmic);
}

TEST(Png, SixteenBitKnownCodes) {
  const std::vector<KnownValue> linear = {
      {0.0, 0},
      {0.0, 0},
      {1.0, 65535},
      {srgbDecode(32768.0 / 65535.0), 32768},
      {srgbDecode(1000.0 / 65535.0), 1000},  // on the linear segment of sRGB
      {srgbDecode(65000.0 / 65535.0), 65000},
  };
  ToneMapSettings settings;
  settings.curve = ToneCurve::Linear;
  settings.bits = 16;
  settings.dither = false;
  auto bytes = encodePng(imageFromRow(linear), settings, {});
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto png = decodePng(bytes.value());
  ASSERT_TRUE(png.ok()) << png.error().message;
  EXPECT_EQ(png->bits, 16);
  expectCodes(png.value(), linear);

  settings.curve = ToneCurve::Filmic;
  const std::vector<KnownValue> filmic = {{0.0, 0}, {0.0, 0}, {100.0, 65535}};
  auto filmicPng = decodePng(encodePng(imageFromRow(filmic), settings, {}).value());
  ASSERT_TRUE(filmicPng.ok());
  expectCodes(filmicPng.value(), filmic);
}

TEST(Png, TextAndColourChunks) {
  ToneMapSettings settings;
  settings.exposure_ev = -1.25;
  settings.curve = ToneCurve::Filmic;
  settings.bits = 16;
  settings.dither = true;
  const Attributes text = {{"Software", "cumulus"}, {"cumulus:request_hash", "0123456789abcdef"}, {"empty", ""}};
  auto bytes = encodePng(makePattern(8, 8), settings, text);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto png = decodePng(bytes.value());
  ASSERT_TRUE(png.ok()) << png.error().message;
  const Attributes expected = {
      {"Software", "cumulus"},
      {"cumulus:request_hash", "0123456789abcdef"},
      {"empty", ""},
      {"cumulus:exposure_ev", "-1.25"},
      {"cumulus:tone_curve", "filmic"},
      {"cumulus:bits", "16"},
      {"cumulus:dither", "true"},
      {"cumulus:transfer", "sRGB"},
  };
  EXPECT_EQ(png->text, expected);

  const std::vector<std::string> types = pngChunkTypes(bytes.value());
  ASSERT_FALSE(types.empty());
  EXPECT_EQ(types.front(), "IHDR");
  EXPECT_EQ(types.back(), "IEND");
  EXPECT_EQ(std::count(types.begin(), types.end(), "sRGB"), 1);
  EXPECT_EQ(std::count(types.begin(), types.end(), "tEXt"), std::ptrdiff_t(expected.size()));
  EXPECT_EQ(std::count(types.begin(), types.end(), "tIME"), 0);  // a clock would break byte identity
}

TEST(Png, InvalidSettingsAndTextAreRejected) {
  const FloatImage image = makePattern(4, 4);
  for (int bits : {0, 1, 12, 32}) {
    ToneMapSettings settings;
    settings.bits = bits;
    auto bytes = encodePng(image, settings, {});
    ASSERT_FALSE(bytes.ok()) << bits;
    EXPECT_EQ(bytes.error().kind, ErrorKind::InvalidArgument);
  }
  const std::vector<Attributes> badText = {
      {{"", "x"}},
      {{std::string(80, 'k'), "x"}},
      {{" lead", "x"}},
      {{"trail ", "x"}},
      {{"dou  ble", "x"}},
      {{"tab\tkey", "x"}},
      {{"nul", std::string("a\0b", 3)}},
      {{"cumulus:bits", "8"}},  // reserved for the encoder's own record
  };
  for (const auto& text : badText) {
    auto bytes = encodePng(image, ToneMapSettings{}, text);
    ASSERT_FALSE(bytes.ok()) << text.begin()->first;
    EXPECT_EQ(bytes.error().kind, ErrorKind::InvalidArgument);
  }
  EXPECT_TRUE(encodePng(image, ToneMapSettings{}, {{std::string(79, 'k'), "x"}, {"one space", "x"}}).ok());
  auto empty = encodePng(FloatImage(), ToneMapSettings{}, {});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().kind, ErrorKind::InvalidArgument);
}

TEST(Png, DitheredOutputIsDeterministicAndUnbiased) {
  for (int bits : {8, 16}) {
    const double maxCode = double((1u << bits) - 1);
    const double exactCode = std::floor(0.37 * maxCode) + 0.3;  // between two codes
    FloatImage flat(96, 64);
    const float linear = float(srgbDecode(exactCode / maxCode));
    flat.fill(linear, linear, linear, 1.0f);
    // The float image holds a slightly different value; this is the code it really asks for.
    const double requested = srgbEncode(double(linear)) * maxCode;
    ToneMapSettings settings;
    settings.curve = ToneCurve::Linear;
    settings.bits = bits;
    settings.dither = false;
    auto plain = decodePng(encodePng(flat, settings, {}).value());
    ASSERT_TRUE(plain.ok());
    const uint16_t undithered = plain->samples[0];
    EXPECT_EQ(double(undithered), std::floor(requested + 0.5));
    for (uint16_t s : plain->samples) ASSERT_EQ(s, undithered);

    settings.dither = true;
    auto first = encodePng(flat, settings, {});
    auto second = encodePng(flat, settings, {});
    ASSERT_TRUE(first.ok() && second.ok());
    EXPECT_EQ(first.value(), second.value());
    auto dithered = decodePng(first.value());
    ASSERT_TRUE(dithered.ok());
    double sum = 0.0;
    size_t changed = 0;
    for (uint16_t s : dithered->samples) {
      sum += s;
      changed += s != undithered;
      EXPECT_LE(std::abs(double(s) - requested), 1.5);
    }
    const double mean = sum / double(dithered->samples.size());
    EXPECT_LE(std::abs(mean - double(undithered)), 0.5) << bits << " bits";
    EXPECT_NEAR(mean, requested, 0.02) << bits << " bits";
    EXPECT_GT(changed, dithered->samples.size() / 10) << "dither must change some codes";
  }
}

TEST(Png, IdenticalEncodesAreByteIdenticalAndMatchTheFile) {
  TempDir dir;
  ToneMapSettings settings;
  const Attributes text = {{"z", "last"}, {"a", "first"}};
  auto first = encodePng(makePattern(), settings, text);
  auto second = encodePng(makePattern(), settings, text);
  ASSERT_TRUE(first.ok() && second.ok());
  EXPECT_EQ(first.value(), second.value());

  const fs::path path = dir.path() / "nested" / "sky.png";
  Status written = writePng(path, makePattern(), settings, text);
  ASSERT_TRUE(written.ok()) << written.error().message;
  auto fileBytes = readFileBytes(path);
  ASSERT_TRUE(fileBytes.ok());
  EXPECT_EQ(fileBytes.value(), first.value());
}

TEST(Png, WriteUnderARegularFileFailsWithoutLeavingATempFile) {
  TempDir dir;
  const fs::path blocker = dir.path() / "not_a_dir";
  { std::ofstream(blocker) << "x"; }
  Status written = writePng(blocker / "sky.png", makePattern(4, 4), ToneMapSettings{}, {});
  ASSERT_FALSE(written.ok());
  EXPECT_EQ(written.error().kind, ErrorKind::Io);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"not_a_dir"});
}

TEST(Png, GarbageAndTruncatedInputIsAnError) {
  const std::vector<std::vector<uint8_t>> garbage = {
      {},
      {0x89, 'P', 'N', 'G'},
      {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'},  // signature only
      std::vector<uint8_t>(1000, 0x42),
  };
  for (const auto& bytes : garbage) {
    auto png = decodePng(bytes);
    ASSERT_FALSE(png.ok()) << bytes.size() << " bytes";
    EXPECT_EQ(png.error().kind, ErrorKind::Corrupt);
  }
  ToneMapSettings settings;
  settings.bits = 16;
  auto encoded = encodePng(makePattern(20, 20), settings, {{"k", "v"}});
  ASSERT_TRUE(encoded.ok());
  const std::vector<uint8_t>& full = encoded.value();
  for (size_t cut = 0; cut < full.size(); cut += 1 + cut / 16) {
    std::vector<uint8_t> truncated(full.begin(), full.begin() + std::ptrdiff_t(cut));
    auto png = decodePng(truncated);
    EXPECT_FALSE(png.ok()) << "cut at " << cut << " of " << full.size();
  }
  // A flipped byte inside IDAT breaks its CRC, which libpng treats as fatal for critical chunks.
  std::vector<uint8_t> flipped = full;
  flipped[full.size() / 2] ^= 0xff;
  auto png = decodePng(flipped);
  ASSERT_FALSE(png.ok());
  EXPECT_EQ(png.error().kind, ErrorKind::Corrupt);
}

// ---------------------------------------------------------------------------------------------
// Metrics

// Reference values are multiples of 1/64 and the offset is 1/8, so every difference is exact and
// the expected metrics can be computed in closed form.
FloatImage makeReference() {
  FloatImage image(16, 9);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < 4; ++c) image.pixel(x, y)[c] = float((x * 3 + y * 5 + c * 11) % 97) / 64.0f;
  return image;
}

TEST(Metrics, ConstantOffset) {
  const FloatImage reference = makeReference();
  FloatImage actual = reference;
  const double offset = 0.125;
  double peak = 0.0, sum = 0.0, sumSquares = 0.0;
  for (size_t i = 0; i < actual.rgba.size(); ++i) {
    if (i % 4 == 3) {
      actual.rgba[i] = 100.0f;  // alpha is ignored
      continue;
    }
    actual.rgba[i] = reference.rgba[i] + float(offset);
    peak = std::max(peak, double(reference.rgba[i]));
    sum += reference.rgba[i];
    sumSquares += double(reference.rgba[i]) * reference.rgba[i];
  }
  const double n = double(reference.pixelCount() * 3);
  auto m = compare(actual, reference);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_NEAR(m->rmse, offset, 1e-15);
  EXPECT_EQ(m->maxAbsError, offset);
  EXPECT_NEAR(m->psnr_db, 20.0 * std::log10(peak / offset), 1e-12);
  EXPECT_NEAR(m->meanReference, sum / n, 1e-15);
  EXPECT_NEAR(m->relativeRmse, offset / std::sqrt(sumSquares / n), 1e-15);
  EXPECT_DOUBLE_EQ(peak, 96.0 / 64.0);  // the pattern's max, so psnr uses the right peak

  // Symmetric in sign.
  for (size_t i = 0; i < actual.rgba.size(); ++i)
    if (i % 4 != 3) actual.rgba[i] = reference.rgba[i] - float(offset);
  auto negative = compare(actual, reference);
  ASSERT_TRUE(negative.ok());
  EXPECT_NEAR(negative->rmse, offset, 1e-15);
  EXPECT_EQ(negative->maxAbsError, offset);
}

TEST(Metrics, IdenticalAndZeroImages) {
  const FloatImage reference = makeReference();
  auto same = compare(reference, reference);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->rmse, 0.0);
  EXPECT_EQ(same->relativeRmse, 0.0);
  EXPECT_EQ(same->maxAbsError, 0.0);
  EXPECT_EQ(same->psnr_db, std::numeric_limits<double>::infinity());

  const FloatImage black(4, 4);
  auto bothZero = compare(black, black);
  ASSERT_TRUE(bothZero.ok());
  EXPECT_EQ(bothZero->relativeRmse, 0.0);
  EXPECT_EQ(bothZero->meanReference, 0.0);

  FloatImage grey(4, 4);
  grey.fill(0.5f, 0.5f, 0.5f, 1.0f);
  auto againstBlack = compare(grey, black);
  ASSERT_TRUE(againstBlack.ok());
  EXPECT_EQ(againstBlack->rmse, 0.5);
  EXPECT_EQ(againstBlack->relativeRmse, std::numeric_limits<double>::infinity());
  EXPECT_EQ(againstBlack->psnr_db, -std::numeric_limits<double>::infinity());

  auto empty = compare(FloatImage(), FloatImage());
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->rmse, 0.0);
}

TEST(Metrics, SingleOutlierAndNan) {
  const FloatImage reference = makeReference();
  FloatImage actual = reference;
  actual.pixel(3, 4)[1] += 2.0f;
  auto m = compare(actual, reference);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->maxAbsError, 2.0);
  EXPECT_NEAR(m->rmse, std::sqrt(4.0 / double(reference.pixelCount() * 3)), 1e-15);

  actual.pixel(0, 0)[0] = std::nanf("");
  auto withNan = compare(actual, reference);
  ASSERT_TRUE(withNan.ok());
  EXPECT_TRUE(std::isnan(withNan->rmse));
  EXPECT_TRUE(std::isnan(withNan->maxAbsError));
}

TEST(Metrics, SizeMismatchIsAnError) {
  auto m = compare(FloatImage(4, 3), FloatImage(3, 4));
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().kind, ErrorKind::InvalidArgument);
  FloatImage broken(4, 4);
  broken.rgba.resize(3);
  EXPECT_EQ(compare(broken, FloatImage(4, 4)).error().kind, ErrorKind::InvalidArgument);
}

TEST(Metrics, DiffImageIsAbsoluteDifferenceWithOpaqueAlpha) {
  FloatImage a(2, 1), r(2, 1);
  a.pixel(0, 0)[0] = 1.0f;
  a.pixel(0, 0)[1] = 0.25f;
  a.pixel(0, 0)[2] = -3.0f;
  a.pixel(0, 0)[3] = 0.0f;
  r.pixel(0, 0)[0] = 0.5f;
  r.pixel(0, 0)[1] = 1.0f;
  r.pixel(0, 0)[2] = 1.0f;
  r.pixel(0, 0)[3] = 0.0f;
  const FloatImage d = diffImage(a, r);
  ASSERT_EQ(d.width, 2);
  ASSERT_EQ(d.height, 1);
  EXPECT_EQ(d.pixel(0, 0)[0], 0.5f);
  EXPECT_EQ(d.pixel(0, 0)[1], 0.75f);
  EXPECT_EQ(d.pixel(0, 0)[2], 4.0f);
  EXPECT_EQ(d.pixel(0, 0)[3], 1.0f);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(d.pixel(1, 0)[c], 0.0f);
  EXPECT_EQ(d.pixel(1, 0)[3], 1.0f);
}

}  // namespace
}  // namespace cumulus::image
