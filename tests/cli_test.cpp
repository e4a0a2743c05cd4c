// End-to-end tests of the `cumulus` command line: exit codes, error messages, and the files it
// writes (decoded again with the project's own EXR/PNG readers). Renders are tiny (64x36) so the
// whole file stays within a few seconds on lavapipe.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/files.hpp"
#include "image/exr.hpp"
#include "image/png.hpp"

namespace fs = std::filesystem;
using namespace cumulus;

namespace {

struct RunResult {
  int exitCode = -1;  // the process's exit status; 128 + signal when it was killed
  std::string out, err;
  // For failure messages.
  std::string describe() const { return "exit " + std::to_string(exitCode) + "\n--- stdout\n" + out + "--- stderr\n" + err; }
};

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string slurp(const fs::path& p) {
  auto t = readFileText(p);
  return t.ok() ? t.value() : std::string();
}

bool contains(const std::string& haystack, const std::string& needle) { return haystack.find(needle) != std::string::npos; }

std::vector<std::string> listDir(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// Each test gets a fresh working directory (scene files, outputs, captured streams) and its own
// LUT cache, so no test depends on what another left behind or on the user's ~/.cache. It lives
// in the build tree's scratch directory, is emptied before the test and kept when the test
// fails, for inspection.
class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
#ifdef CUMULUS_TEST_OUT_DIR
    const fs::path root = fs::path(CUMULUS_TEST_OUT_DIR) / "cli";
#else
    const fs::path root = fs::temp_directory_path() / ("cumulus-cli-test-" + std::to_string(::getpid()));
#endif
    dir_ = root / (std::string(info->test_suite_name()) + "." + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cache_ = dir_ / "cache";
  }
  void TearDown() override {
    if (HasFailure()) {
      std::fprintf(stderr, "(test files kept in %s)\n", dir_.c_str());
      return;
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  // Runs `cumulus args...` in the test directory with stdout and stderr captured to files.
  RunResult run(const std::vector<std::string>& args, const std::optional<std::string>& stdinText = std::nullopt) {
    const fs::path outFile = dir_ / ".stdout", errFile = dir_ / ".stderr", inFile = dir_ / ".stdin";
    std::string cmd = "cd " + shellQuote(dir_.string()) + " && CUMULUS_CACHE_DIR=" + shellQuote(cache_.string()) + " " +
                      shellQuote(CUMULUS_CLI_PATH);
    for (const auto& a : args) cmd += " " + shellQuote(a);
    if (stdinText) {
      writeText(inFile, *stdinText);
      cmd += " < " + shellQuote(inFile.string());
    } else {
      cmd += " < /dev/null";
    }
    cmd += " > " + shellQuote(outFile.string()) + " 2> " + shellQuote(errFile.string());
    const int status = std::system(cmd.c_str());
    RunResult r;
    if (status == -1)
      r.exitCode = -1;
    else if (WIFEXITED(status))
      r.exitCode = WEXITSTATUS(status);
    else if (WIFSIGNALED(status))
      r.exitCode = 128 + WTERMSIG(status);
    r.out = slurp(outFile);
    r.err = slurp(errFile);
    std::error_code ec;
    for (const auto& f : {outFile, errFile, inFile}) fs::remove(f, ec);
    return r;
  }

  fs::path writeText(const fs::path& name, const std::string& text) {
    const fs::path p = name.is_absolute() ? name : dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  fs::path path(const std::string& name) const { return dir_ / name; }
  // Files in the test directory other than the cache.
  std::vector<std::string> outputs() const {
    auto names = listDir(dir_);
    names.erase(std::remove(names.begin(), names.end(), "cache"), names.end());
    return names;
  }

  fs::path dir_, cache_;
};

// Clear sky: each test has its own empty cache, and the clouds' tables take ~40 s to compute
// (the golden and server tests cover clouds with a shared cache).
const char* kSmallScene = R"({"clouds":{"coverage":0},"output":{"width":64,"height":36}})";

// Decodes the EXR at `p` (failing the test if it does not decode).
image::FloatImage readExrOrFail(const fs::path& p, image::Attributes* attrs) {
  auto img = image::readExr(p, attrs);
  EXPECT_TRUE(img.ok()) << p << ": " << (img.ok() ? "" : img.error().message);
  return img.ok() ? img.value() : image::FloatImage{};
}

std::optional<image::DecodedPng> readPngOrFail(const fs::path& p) {
  auto bytes = readFileBytes(p);
  EXPECT_TRUE(bytes.ok()) << p;
  if (!bytes.ok()) return std::nullopt;
  auto png = image::decodePng(*bytes);
  EXPECT_TRUE(png.ok()) << p << ": " << (png.ok() ? "" : png.error().message);
  if (!png.ok()) return std::nullopt;
  return png.value();
}

std::vector<uint8_t> bytesOf(const fs::path& p) {
  auto b = readFileBytes(p);
  EXPECT_TRUE(b.ok()) << p;
  return b.ok() ? b.value() : std::vector<uint8_t>{};
}

// --------------------------------------------------------------------- usage and errors

TEST_F(Cli, VersionPrintsTheRendererName) {
  const RunResult r = run({"version"});
  EXPECT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_EQ(r.out.rfind("cumulus ", 0), 0u) << r.describe();
  EXPECT_GT(r.out.size(), std::string("cumulus \n").size()) << "no version number: " << r.out;
}

TEST_F(Cli, NoArgumentsIsAUsageError) {
  const RunResult r = run({});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "usage:")) << r.describe();
}

TEST_F(Cli, HelpPrintsUsageAndSucceeds) {
  const RunResult r = run({"--help"});
  EXPECT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_TRUE(contains(r.out, "usage:")) << r.describe();
}

TEST_F(Cli, UnknownCommandIsAUsageError) {
  const RunResult r = run({"rendr"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "rendr")) << r.describe();
  EXPECT_TRUE(contains(r.err, "usage:")) << r.describe();
}

TEST_F(Cli, UnknownOptionIsAUsageError) {
  const RunResult r = run({"render", "--frobnicate"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "--frobnicate")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

TEST_F(Cli, OptionWithoutValueIsAUsageError) {
  const RunResult r = run({"render", "-o"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "--output")) << r.describe();
}

TEST_F(Cli, BadFormatOptionIsAUsageError) {
  writeText("s.json", kSmallScene);
  const RunResult r = run({"render", "s.json", "--format", "jpg", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "--format")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"s.json"});
}

TEST_F(Cli, InvalidSceneNamesTheFieldAndWritesNothing) {
  writeText("bad.json", R"({"camera":{"vfov_deg":0}})");
  const RunResult r = run({"render", "bad.json", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "camera.vfov_deg")) << r.describe();
  EXPECT_TRUE(contains(r.err, "bad.json")) << "the message should say which file: " << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"bad.json"});
}

TEST_F(Cli, InvalidSceneListsEveryError) {
  writeText("bad.json", R"({"camera":{"vfov_deg":0},"output":{"format":"jpg"}})");
  const RunResult r = run({"render", "bad.json", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "camera.vfov_deg")) << r.describe();
  EXPECT_TRUE(contains(r.err, "output.format")) << r.describe();
}

TEST_F(Cli, MalformedSceneReportsTheBytePosition) {
  writeText("broken.json", R"({"camera": {"vfov_deg": 60,}})");
  const RunResult r = run({"render", "broken.json", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "byte")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"broken.json"});
}

TEST_F(Cli, OverflowingNumberInSceneIsAnInputErrorNotACrash) {
  // 1e400 overflows a double; the CLI must reject it like any other bad value (exit 2), not
  // die from an uncaught exception (SIGABRT, exit 134).
  writeText("huge.json", R"({"camera":{"vfov_deg":1e400}})");
  const RunResult r = run({"render", "huge.json", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "cumulus:")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"huge.json"});
}

TEST_F(Cli, MissingSceneFileFails) {
  const RunResult r = run({"render", "no-such-scene.json", "-o", "x"});
  EXPECT_NE(r.exitCode, 0) << r.describe();
  EXPECT_LT(r.exitCode, 128) << "crashed: " << r.describe();
  EXPECT_TRUE(contains(r.err, "no-such-scene.json")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

TEST_F(Cli, PrecomputeRejectsNoCache) {
  const RunResult r = run({"precompute", "--no-cache"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
}

// ------------------------------------------------------------------------------ rendering

TEST_F(Cli, RenderWritesDecodableExrAndPng) {
  writeText("s.json", kSmallScene);
  const RunResult r = run({"render", "s.json", "-o", "x"});
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  ASSERT_TRUE(fs::exists(path("x.exr"))) << r.describe();
  ASSERT_TRUE(fs::exists(path("x.png"))) << r.describe();
  EXPECT_EQ(outputs(), (std::vector<std::string>{"s.json", "x.exr", "x.png"})) << "stray files (temp files?)";

  image::Attributes attrs;
  const image::FloatImage exr = readExrOrFail(path("x.exr"), &attrs);
  EXPECT_EQ(exr.width, 64);
  EXPECT_EQ(exr.height, 36);
  ASSERT_EQ(exr.rgba.size(), size_t(64) * 36 * 4);

  // The header carries the canonical request and the renderer that made it.
  ASSERT_TRUE(attrs.count("cumulus:request")) << "no cumulus:request attribute";
  const auto req = nlohmann::json::parse(attrs["cumulus:request"], nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(req.is_discarded()) << attrs["cumulus:request"];
  EXPECT_EQ(req["output"]["width"], 64);
  EXPECT_EQ(req["output"]["height"], 36);
  EXPECT_EQ(req["camera"]["vfov_deg"], 60.0);  // defaults are spelled out
  ASSERT_TRUE(attrs.count("cumulus:renderer"));
  const RunResult v = run({"version"});
  EXPECT_EQ(attrs["cumulus:renderer"] + "\n", v.out);

  // Linear radiance: every colour sample finite and strictly positive (sky and lit ground).
  size_t bad = 0;
  for (size_t i = 0; i < exr.pixelCount(); ++i)
    for (int c = 0; c < 3; ++c) {
      const float x = exr.rgba[4 * i + c];
      if (!std::isfinite(x) || !(x > 0.0f)) ++bad;
    }
  EXPECT_EQ(bad, 0u) << "non-finite or non-positive samples";
  // The sky overhead (top row, 30 degrees up) is blue: Rayleigh scattering.
  double red = 0, blue = 0;
  for (int x = 0; x < exr.width; ++x) {
    red += exr.pixel(x, 0)[0];
    blue += exr.pixel(x, 0)[2];
  }
  EXPECT_GT(blue, red);

  const auto png = readPngOrFail(path("x.png"));
  ASSERT_TRUE(png.has_value());
  EXPECT_EQ(png->width, 64);
  EXPECT_EQ(png->height, 36);
  EXPECT_EQ(png->bits, 8);
  EXPECT_EQ(png->channels, 3);
  ASSERT_EQ(png->samples.size(), size_t(64) * 36 * 3);
  EXPECT_GT(*std::max_element(png->samples.begin(), png->samples.end()), 0) << "all-black PNG";
  ASSERT_TRUE(png->text.count("cumulus:request"));
  EXPECT_EQ(png->text.at("cumulus:request"), attrs["cumulus:request"]);
}

TEST_F(Cli, RenderKindsWriteEnvironmentMapsAndSequences) {
  writeText("s.json", kSmallScene);
  const RunResult pano = run({"render", "s.json", "--kind", "panorama", "--format", "exr", "-o", "pano"});
  ASSERT_EQ(pano.exitCode, 0) << pano.describe();
  image::Attributes attrs;
  const image::FloatImage p = readExrOrFail(path("pano.exr"), &attrs);
  EXPECT_EQ(p.width, 64);
  EXPECT_EQ(p.height, 32);
  EXPECT_NE(attrs["cumulus:request"].find("\"equirect\""), std::string::npos);
  const RunResult seq = run({"render", "s.json", "--kind", "sequence", "--frames", "3", "--time-step", "30", "--format",
                             "png", "-o", "seq"});
  ASSERT_EQ(seq.exitCode, 0) << seq.describe();
  EXPECT_EQ(outputs(), (std::vector<std::string>{"pano.exr", "s.json", "seq_0000.png", "seq_0001.png", "seq_0002.png"}));
  // Not a terminal: no progress bar in the captured stderr.
  EXPECT_FALSE(contains(seq.err, "steps")) << seq.err;
  // A sequence of one frame is still named as a sequence.
  const RunResult one = run({"render", "s.json", "--kind", "sequence", "--frames", "1", "--format", "png", "-o", "one"});
  ASSERT_EQ(one.exitCode, 0) << one.describe();
  EXPECT_TRUE(fs::exists(path("one_0000.png")));
}

TEST_F(Cli, RenderKindErrorsAreUsageErrors) {
  writeText("s.json", kSmallScene);
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"render", "s.json", "--kind", "timelapse"},
           {"render", "s.json", "--kind", "panorama", "--frames", "2"},
           {"render", "s.json", "--kind", "sequence", "--frames", "0"},
           {"render", "s.json", "--kind", "sequence", "--frames", "99999999999999999999"},
           {"render", "s.json", "--kind", "sequence", "--frames", "2", "--repeat", "2"},
       }) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exitCode, 2) << args[3] << " " << r.describe();
  }
  EXPECT_EQ(outputs(), (std::vector<std::string>{"s.json"}));
}

TEST_F(Cli, RenderIsByteIdenticalAcrossRunsAndCacheStates) {
  // The first run computes the tables into the empty cache, the second loads them: outputs must
  // match byte for byte, so cached tables are exactly the computed ones and nothing in the
  // files (time stamps, paths) varies between runs.
  writeText("s.json", kSmallScene);
  const RunResult a = run({"render", "s.json", "-o", "a"});
  ASSERT_EQ(a.exitCode, 0) << a.describe();
  EXPECT_TRUE(contains(a.err, "computed")) << "first run should fill the cache: " << a.describe();
  const RunResult b = run({"render", "s.json", "-o", "b"});
  ASSERT_EQ(b.exitCode, 0) << b.describe();
  EXPECT_FALSE(contains(b.err, "computed")) << "second run should use the cache: " << b.describe();
  const auto exrA = bytesOf(path("a.exr")), exrB = bytesOf(path("b.exr"));
  const auto pngA = bytesOf(path("a.png")), pngB = bytesOf(path("b.png"));
  ASSERT_FALSE(exrA.empty());
  ASSERT_FALSE(pngA.empty());
  EXPECT_TRUE(exrA == exrB) << "EXR differs between runs";
  EXPECT_TRUE(pngA == pngB) << "PNG differs between runs";
}

TEST_F(Cli, FormatOptionOverridesTheScene) {
  writeText("s.json", kSmallScene);  // output.format defaults to "both"
  const RunResult r = run({"render", "s.json", "--format", "exr", "-o", "only"});
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_TRUE(fs::exists(path("only.exr")));
  EXPECT_FALSE(fs::exists(path("only.png")));
  // The recorded request is the one actually rendered, override included.
  image::Attributes attrs;
  readExrOrFail(path("only.exr"), &attrs);
  const auto req = nlohmann::json::parse(attrs["cumulus:request"], nullptr, false);
  ASSERT_FALSE(req.is_discarded());
  EXPECT_EQ(req["output"]["format"], "exr");
}

TEST_F(Cli, RenderReadsTheSceneFromStdin) {
  // A size unlike the other tests', so the output can only have come from this scene.
  const RunResult r = run({"render", "-", "--format=png", "-o", "piped"},
                          std::string(R"({"clouds":{"coverage":0},"output":{"width":40,"height":20}})"));
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_FALSE(fs::exists(path("piped.exr")));
  const auto png = readPngOrFail(path("piped.png"));
  ASSERT_TRUE(png.has_value());
  EXPECT_EQ(png->width, 40);
  EXPECT_EQ(png->height, 20);
}

TEST_F(Cli, InvalidSceneOnStdinNamesTheField) {
  const RunResult r = run({"render", "-", "-o", "x"}, std::string(R"({"output":{"width":0}})"));
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "output.width")) << r.describe();
  EXPECT_TRUE(contains(r.err, "standard input")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

// ----------------------------------------------------------------------------- lut, precompute, info

TEST_F(Cli, LutDumpWritesTheTransmittanceTable) {
  const RunResult r = run({"lut", "dump", "transmittance", "-o", "t.exr"});
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  image::Attributes attrs;
  const image::FloatImage t = readExrOrFail(path("t.exr"), &attrs);
  EXPECT_EQ(t.width, 256);
  EXPECT_EQ(t.height, 64);
  EXPECT_EQ(attrs["cumulus:lut"], "transmittance");
  EXPECT_EQ(attrs["cumulus:lut_size"], "256x64x1");
  // Transmittance is a fraction: finite and within [0, 1] everywhere.
  size_t bad = 0;
  for (size_t i = 0; i < t.pixelCount(); ++i)
    for (int c = 0; c < 3; ++c) {
      const float x = t.rgba[4 * i + c];
      if (!std::isfinite(x) || x < 0.0f || x > 1.0f) ++bad;
    }
  EXPECT_EQ(bad, 0u);
}

TEST_F(Cli, LutDumpOfUnknownTableIsAUsageError) {
  const RunResult r = run({"lut", "dump", "nosuch", "-o", "f.exr"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "nosuch")) << r.describe();
  EXPECT_FALSE(fs::exists(path("f.exr")));
}

TEST_F(Cli, LutDumpWithoutOutputIsAUsageError) {
  const RunResult r = run({"lut", "dump", "transmittance"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
}

TEST_F(Cli, PrecomputeFillsTheCacheOnce) {
  const RunResult first = run({"precompute"});
  ASSERT_EQ(first.exitCode, 0) << first.describe();
  EXPECT_TRUE(contains(first.out, "computed")) << first.describe();
  EXPECT_FALSE(contains(first.out, "already cached")) << first.describe();
  ASSERT_TRUE(fs::is_directory(cache_));
  EXPECT_FALSE(listDir(cache_).empty()) << "nothing was written to " << cache_;

  const RunResult second = run({"precompute"});
  ASSERT_EQ(second.exitCode, 0) << second.describe();
  EXPECT_TRUE(contains(second.out, "already cached")) << second.describe();
}

TEST_F(Cli, ParticleRejectsBadArgumentsBeforeAnyWork) {
  // Each of these must fail fast with exit 2 naming the option, and write nothing.
  const std::vector<std::vector<std::string>> cases = {
      {"particle"},                                                // no -o
      {"particle", "-o", "p", "--sun", "1,2"},                      // not 3 numbers
      {"particle", "-o", "p", "--sun", "0,0,0"},                    // no direction
      {"particle", "-o", "p", "--size", "0x10"},                    // empty image
      {"particle", "-o", "p", "--sigma-t-per-m", "-1"},             // negative extinction
      {"particle", "-o", "p", "--camera", "fisheye"},               // unknown camera
      {"particle", "-o", "p", "--radius-m", "2", "--distance-m", "1"},  // camera inside the sphere
      {"particle", "-o", "p", "--phase", "rayleigh"},               // unknown phase
  };
  for (const auto& args : cases) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exitCode, 2) << r.describe();
  }
  EXPECT_EQ(outputs(), std::vector<std::string>{});
}

TEST_F(Cli, ReferenceRejectsBadArgumentsAndWritesAClearSkyBlack) {
  const std::vector<std::vector<std::string>> cases = {
      {"reference", "-o", "r", "--spp", "0"},          // no samples
      {"reference", "-o", "r", "--spp", "many"},       // not a number
      {"reference", "-o", "r", "--size", "10"},        // not WxH
      {"reference", "a.json", "b.json"},               // two scenes
      {"reference", "-o", "r", "--sample-seed", "-1"}, // seeds are 0 .. 2^31 - 1
      {"reference", "-o", "r", "--billows", "--homogeneous"},  // billows need the density
  };
  for (const auto& args : cases) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exitCode, 2) << r.describe();
  }
  writeText("cube.json", R"({"camera":{"kind":"cubemap"},"output":{"width":8,"height":48}})");
  const RunResult cube = run({"reference", "cube.json", "-o", "r"});
  EXPECT_EQ(cube.exitCode, 2) << cube.describe();
  EXPECT_TRUE(contains(cube.err, "perspective")) << cube.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"cube.json"});
  // No clouds: every pixel black, and the file says what it is.
  writeText("s.json", kSmallScene);
  const RunResult r = run({"reference", "s.json", "-o", "r", "--spp", "2", "--components", "--quiet"});
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  for (const char* name : {"r.exr", "r.single.exr", "r.multiple.exr"}) {
    image::Attributes attrs;
    const image::FloatImage img = readExrOrFail(path(name), &attrs);
    EXPECT_EQ(img.width, 64);
    EXPECT_EQ(img.height, 36);
    for (size_t i = 0; i < img.pixelCount(); ++i) ASSERT_EQ(img.rgba[4 * i], 0.0f) << name;
    EXPECT_TRUE(contains(attrs["cumulus:reference"], "sun only, in a vacuum")) << name;
  }
}

TEST_F(Cli, ReferenceSampleSeedGivesAnotherEstimateOfTheSameClouds) {
  // A cloud overhead at 32 x 18, one sample per pixel: the seed must change the samples (the
  // bytes) and nothing else (the same seed, the same bytes).
  writeText("c.json", R"({"clouds":{"coverage":0.6},"camera":{"pitch_deg":60},"output":{"width":32,"height":18}})");
  auto render = [&](const std::string& seed, const std::string& out, bool billows = false) {
    std::vector<std::string> args = {"reference", "c.json", "-o", out, "--spp", "1", "--sample-seed", seed, "--quiet"};
    if (billows) args.push_back("--billows");
    const RunResult r = run(args);
    EXPECT_EQ(r.exitCode, 0) << r.describe();
    image::Attributes attrs;
    const image::FloatImage img = readExrOrFail(path(out + ".exr"), &attrs);
    EXPECT_TRUE(contains(attrs["cumulus:reference"], "sample seed " + seed)) << attrs["cumulus:reference"];
    EXPECT_EQ(contains(attrs["cumulus:reference"], "billowed outlines"), billows) << attrs["cumulus:reference"];
    return img.rgba;
  };
  const std::vector<float> a = render("1", "a"), again = render("1", "b"), other = render("2", "c");
  EXPECT_EQ(a, again);
  EXPECT_NE(a, other);
  EXPECT_NE(a, render("1", "d", true)) << "--billows takes the outlines' shells out of the medium";
  double sum = 0.0;
  for (float v : a) sum += v;
  EXPECT_GT(sum, 0.0) << "the scene has no cloud in view: the test sees nothing";
}

TEST_F(Cli, BenchRejectsBadArguments) {
  EXPECT_EQ(run({"bench", "nosuch"}).exitCode, 2);
  EXPECT_EQ(run({"bench", "--repeat", "1"}).exitCode, 2);
  EXPECT_EQ(run({"bench", "--size", "10"}).exitCode, 2);
  const RunResult timing = run({"bench", "--pass-timing", "wall"});
  EXPECT_EQ(timing.exitCode, 2) << timing.describe();
  EXPECT_TRUE(contains(timing.err, "--pass-timing must be auto, timestamps or serial, got 'wall'")) << timing.describe();
}

TEST_F(Cli, RenderRejectsAnUnknownPassTimingAndWritesNothing) {
  writeText("s.json", kSmallScene);
  const RunResult r = run({"render", "s.json", "--timings", "--pass-timing", "gpu", "-o", "x"});
  EXPECT_EQ(r.exitCode, 2) << r.describe();
  EXPECT_TRUE(contains(r.err, "--pass-timing")) << r.describe();
  EXPECT_EQ(outputs(), std::vector<std::string>{"s.json"});
}

TEST_F(Cli, BenchPrintsMediansForTheSky) {
  const RunResult r = run({"bench", "sky", "--repeat", "3", "--size", "64x36"});
  ASSERT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_TRUE(contains(r.out, "median of 3 renders")) << r.describe();
  // lavapipe is a CPU device: auto timing is serial there, and the report says so.
  if (contains(r.out, "llvmpipe")) {
    EXPECT_TRUE(contains(r.out, "serial pass timing")) << r.describe();
  }
  EXPECT_TRUE(contains(r.out, "atmosphere.sky")) << r.describe();
  EXPECT_TRUE(contains(r.out, "whole render (wall, median)")) << r.describe();
  // The process's CPU time per render: a positive number of milliseconds.
  const size_t at = r.out.find("whole render (CPU, median)");
  ASSERT_NE(at, std::string::npos) << r.describe();
  EXPECT_GT(std::atof(r.out.c_str() + at + std::strlen("whole render (CPU, median)")), 0.0) << r.describe();
}

TEST_F(Cli, InfoShowsTheChosenDevice) {
  const RunResult r = run({"info"});
  EXPECT_EQ(r.exitCode, 0) << r.describe();
  EXPECT_TRUE(contains(r.out, "chosen")) << r.describe();
}

}  // namespace
