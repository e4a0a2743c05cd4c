// Golden images of the sky: the renderer's float output for fixed scenes, compared by metric
// with goldens in tests/golden/. CUMULUS_UPDATE_GOLDENS=1 rewrites the goldens instead; on a
// failure the actual image and the difference are written to the test output directory.
// Each scene also has physical checks that hold whatever the golden says.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "common/base64.hpp"
#include "common/files.hpp"
#include "image/png.hpp"
#include "core/environment.hpp"
#include "core/output.hpp"
#include "core/renderer.hpp"
#include "golden_compare.hpp"
#include "gpu_fixture.hpp"
#include "image/exr.hpp"
#include "image/metrics.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "clouds/field.hpp"
#include "clouds/reference.hpp"
#include "lut/cloud_luts.hpp"

namespace cumulus {
namespace {

constexpr int kWidth = 160, kHeight = 90;
using test::clamped;
using test::kGoldenRelativeRmse;

std::filesystem::path sceneDir() { return std::filesystem::path(CUMULUS_GOLDEN_DIR).parent_path() / "scenes"; }

// Validation on; the reference-particle tables (~40 s to compute) cached in the build tree.
// Cached tables are bit-identical to computed ones (CloudLutCache.* tests), so no golden depends
// on what the cache holds.
RendererOptions goldenRendererOptions() {
  RendererOptions o;
  o.vulkan = test::validatedOptions();
  o.cacheDir = (std::filesystem::path(CUMULUS_TEST_OUT_DIR) / "lut-cache").string();
  return o;
}

Renderer& renderer() {
  static std::unique_ptr<Renderer> r = [] {
    auto made = Renderer::create(goldenRendererOptions());
    if (!made) {
      std::fprintf(stderr, "cannot create the renderer: %s\n", made.error().message.c_str());
      std::abort();
    }
    return std::move(made).value();
  }();
  return *r;
}

RenderRequest loadScene(const std::string& name) {
  auto text = readFileText(sceneDir() / (name + ".json"));
  EXPECT_TRUE(text.ok()) << name;
  ParseOutcome parsed = parseRequest(text.ok() ? *text : std::string("{}"));
  EXPECT_TRUE(parsed.ok()) << parsed.describe();
  parsed.request.output.width = kWidth;
  parsed.request.output.height = kHeight;
  return parsed.request;
}

image::FloatImage render(const RenderRequest& request) {
  auto out = renderer().render(request);
  EXPECT_TRUE(out.ok()) << (out.ok() ? "" : out.error().message);
  test::expectNoValidationMessages(renderer().context());
  return out.ok() ? out->image : image::FloatImage();
}

glm::dvec3 at(const image::FloatImage& img, int x, int y) {
  const float* p = img.pixel(x, y);
  return {p[0], p[1], p[2]};
}

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

void checkGolden(const std::string& name, const image::FloatImage& actual, double tolerance = kGoldenRelativeRmse) {
  const auto golden = std::filesystem::path(CUMULUS_GOLDEN_DIR) / (name + ".exr");
  const char* update = std::getenv("CUMULUS_UPDATE_GOLDENS");
  if (update && std::string(update) == "1") {
    ASSERT_TRUE(image::writeExr(golden, actual, image::ExrPixelType::Float, {{"cumulus:golden", name}}).ok());
    std::printf("updated golden %s\n", golden.string().c_str());
    return;
  }
  auto expected = image::readExr(golden);
  ASSERT_TRUE(expected.ok()) << "missing golden " << golden << " (run with CUMULUS_UPDATE_GOLDENS=1 to create it): "
                             << expected.error().message;
  test::expectMatchesGolden(name, actual, *expected, tolerance);
}

// The view direction's pixel for a compass direction, when it is in view (test helper).
struct Pixel { int x, y; };

// The default scene without its clouds and with a level camera: the clear-sky checks below
// (and the "default" golden) are about the atmosphere alone.
RenderRequest clearDefault() {
  RenderRequest req = loadScene("default");
  req.clouds.coverage = 0.0;
  req.camera.pitch_deg = 0.0;
  return req;
}

TEST(GoldenSky, DefaultSceneWithoutClouds) {
  const RenderRequest req = clearDefault();
  const image::FloatImage img = render(req);
  ASSERT_FALSE(img.empty());
  checkGolden("default", img);
  // Blue zenith-ward sky: blue > green > red at the top of the frame, away from the sun.
  const glm::dvec3 top = at(img, 10, 2);
  EXPECT_GT(top.z, top.y);
  EXPECT_GT(top.y, top.x);
  // Brighter and whiter towards the sun (30 degrees right of the view, at the top edge).
  const glm::dvec3 towardSun = at(img, 110, 2), away = at(img, 10, 2);
  EXPECT_GT(luminance(towardSun), 1.2 * luminance(away));
  EXPECT_GT(towardSun.x / towardSun.z, away.x / away.z);
  for (float v : img.rgba) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
}

// The horizon is anti-aliased: a pixel it crosses blends ground and sky by the share of the pixel
// each covers, as the same view rendered at 4 x 4 the resolution and averaged down has it. The
// camera is rolled so that the horizon crosses the rows at every offset: 2 degrees, and 40, where
// a share taken as linear over the pixel's width in zenith angle is off by up to 1/8 of a pixel.
// Largest column errors (below): 0.085 and 0.076 now; 0.086 and 0.163 with that linear share;
// 0.39 and 0.39 drawn by the pixel centre's side alone (before), the horizon in 1-row steps.
TEST(GoldenSky, TheHorizonMatchesASupersampledRender) {
  for (double roll : {2.0, 40.0}) {
    RenderRequest req = clearDefault();
    req.camera.position_m = {0.0, 20.0, 0.0};
    req.camera.roll_deg = roll;
    req.output.width = 320;
    req.output.height = 120;
    const image::FloatImage img = render(req);
    constexpr int kSuper = 4;
    RenderRequest fine = req;
    fine.output.width *= kSuper;
    fine.output.height *= kSuper;
    const image::FloatImage big = render(fine);
    ASSERT_FALSE(img.empty() || big.empty());
    auto superBlue = [&](int x, int y) {
      double sum = 0.0;
      for (int j = 0; j < kSuper; ++j)
        for (int i = 0; i < kSuper; ++i) sum += big.pixel(kSuper * x + i, kSuper * y + j)[2];
      return sum / (kSuper * kSuper);
    };
    // Where each column's centre line crosses the horizon, from the camera's frame: the row
    // whose rays' zenith cosine passes the horizon's.
    const auto frame = Renderer::frameParams(req);
    const glm::dvec3 cam = glm::dvec3(req.camera.position_m) + glm::dvec3(0.0, req.atmosphere.planetRadius_m, 0.0);
    const double sinHorizon = req.atmosphere.planetRadius_m / glm::length(cam);
    const double muHorizon = -std::sqrt(1.0 - sinHorizon * sinHorizon);
    auto muAt = [&](double x, double y) {
      const double ndcX = 2.0 * x / req.output.width - 1.0, ndcY = 1.0 - 2.0 * y / req.output.height;
      const glm::dvec3 d = glm::dvec3(glm::vec3(frame.cameraForward)) +
                           glm::dvec3(glm::vec3(frame.cameraRight)) * (ndcX * frame.projection.x) +
                           glm::dvec3(glm::vec3(frame.cameraUp)) * (ndcY * frame.projection.y);
      return glm::dot(glm::normalize(d), glm::normalize(cam));
    };
    // The error of the pixels around each column's horizon (blue: the grey ground and the blue
    // sky differ most there), over the contrast between the sky above and the ground below the
    // band, summed over the column. What remains is the sky's and the ground's change across
    // the pixel (each side is read at the pixel's centre) and the 4 x 4 render's own, smaller,
    // error.
    constexpr double kColumnError = 0.15;
    const int band = roll > 10.0 ? 3 : 2;  // rows either side: the steeper horizon crosses more
    double worst = 0.0, sum = 0.0;
    int columns = 0;
    for (int x = 0; x < req.output.width; ++x) {
      double lo = 0.0, hi = req.output.height;
      if ((muAt(x + 0.5, lo) > muHorizon) == (muAt(x + 0.5, hi) > muHorizon)) continue;  // not in this column
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        ((muAt(x + 0.5, mid) > muHorizon) == (muAt(x + 0.5, 0.0) > muHorizon) ? lo : hi) = mid;
      }
      const int row = int(0.5 * (lo + hi));
      if (row - band - 1 < 0 || row + band + 1 >= req.output.height) continue;
      const double above = superBlue(x, row - band - 1), below = superBlue(x, row + band + 1);
      const double contrast = std::abs(above - below);
      ASSERT_GT(contrast, 0.05 * above) << "roll " << roll << ", column " << x;
      double e = 0.0;
      for (int y = row - band; y <= row + band; ++y) e += std::abs(img.pixel(x, y)[2] - superBlue(x, y));
      worst = std::max(worst, e / contrast);
      sum += e / contrast;
      ++columns;
    }
    ASSERT_GT(columns, 100) << "roll " << roll;  // at 40 degrees the horizon leaves the frame at the top and bottom
    std::printf("horizon rolled %.0f degrees against the 4 x 4 supersampled render: per column, largest error %.3f, mean %.3f of the "
                "contrast (%d columns)\n",
                roll, worst, sum / columns, columns);
    EXPECT_LT(worst, kColumnError) << "roll " << roll;
  }
}

TEST(GoldenSky, Noon) {
  const image::FloatImage img = render(loadScene("noon"));
  ASSERT_FALSE(img.empty());
  checkGolden("noon", img);
  const glm::dvec3 top = at(img, kWidth / 2, 0);
  EXPECT_GT(top.z, 1.5 * top.x) << "a deep blue high sky at noon";
}

TEST(GoldenSky, LowSun) {
  const image::FloatImage img = render(loadScene("low_sun"));
  ASSERT_FALSE(img.empty());
  checkGolden("low_sun", img);
}

TEST(GoldenSky, Sunset) {
  const image::FloatImage img = render(loadScene("sunset"));
  ASSERT_FALSE(img.empty());
  checkGolden("sunset", img);
}

TEST(GoldenSky, ReddensAsTheSunNearsTheHorizon) {
  // The sky just above the horizon, towards the sun, for a falling sun: its red/blue ratio grows.
  RenderRequest req = clearDefault();
  req.camera.heading_deg = 265.0;
  req.camera.pitch_deg = 0.0;
  req.sun.azimuth_deg = 265.0;
  double previous = 0.0;
  for (double elevation : {45.0, 20.0, 8.0, 2.0}) {
    req.sun.elevation_deg = elevation;
    const image::FloatImage img = render(req);
    ASSERT_FALSE(img.empty());
    const glm::dvec3 nearHorizon = at(img, kWidth / 2 + 20, kHeight / 2 - 4);  // beside the sun, above the horizon
    const double ratio = nearHorizon.x / nearHorizon.z;
    EXPECT_GT(ratio, previous) << "sun at " << elevation << " degrees";
    previous = ratio;
  }
  EXPECT_GT(previous, 1.0) << "with the sun 2 degrees up the horizon sky is redder than blue";
}

TEST(GoldenSky, ToleranceDetectsSmallModelChanges) {
  // The golden tolerance must be tight enough to see a 1 % change of the aerosol density.
  RenderRequest req = clearDefault();
  const image::FloatImage base = render(req);
  req.atmosphere.mieDensityScale = 1.01;
  const image::FloatImage changed = render(req);
  auto m = image::compare(clamped(changed), clamped(base));
  ASSERT_TRUE(m.ok());
  std::printf("a 1 %% Mie density change moves the default scene by %.3g relative RMSE\n", m->relativeRmse);
  EXPECT_GT(m->relativeRmse, kGoldenRelativeRmse);
}

TEST(GoldenSky, SameRequestSameBytes) {
  const RenderRequest req = loadScene("low_sun");
  const image::FloatImage a = render(req), b = render(req);
  ASSERT_EQ(a.rgba.size(), b.rgba.size());
  EXPECT_EQ(std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)), 0);
  auto ea = image::encodeExr(a, image::ExrPixelType::Float, outputAttributes(req));
  auto eb = image::encodeExr(b, image::ExrPixelType::Float, outputAttributes(req));
  ASSERT_TRUE(ea.ok() && eb.ok());
  EXPECT_EQ(*ea, *eb);
}

// ---- single reference particles through the run-time LUT shading path
const lut::CloudLutTables& particleTables() {
  auto t = renderer().cloudLuts();
  if (!t) {
    std::fprintf(stderr, "cannot compute the cloud LUTs: %s\n", t.error().message.c_str());
    std::abort();
  }
  return **t;
}

image::FloatImage renderParticle(double sigma, glm::dvec3 toSun) {
  auto& ctx = renderer().context();
  static auto textures = lut::CloudLutTextures::create(ctx, particleTables());
  EXPECT_TRUE(textures.ok());
  lut::gpu::ParticleRenderParams p{};
  const int size = 96;
  p.cameraPosition_m = glm::vec4(0, 0, 4, 0);  // orthographic, as `cumulus particle` by default
  p.cameraForward = glm::vec4(0, 0, -1, 0);
  p.cameraRight = glm::vec4(1, 0, 0, 0);
  p.cameraUp = glm::vec4(0, 1, 0, 0);
  p.projection = glm::vec4(1.2f, 1.2f, float(size), float(size));
  p.sphere = glm::vec4(0, 0, 0, 1);
  p.medium = glm::vec4(float(sigma), 0.9f, 0.0f, float(particleTables().scattering.minOpticalRadius));
  p.toSun = glm::vec4(glm::vec3(glm::normalize(toSun)), 0.0f);
  p.scatSize = glm::vec4(particleTables().scattering.size);
  auto img = lut::renderParticle(ctx, *textures, p);
  EXPECT_TRUE(img.ok()) << (img.ok() ? "" : img.error().message);
  test::expectNoValidationMessages(ctx);
  return img.ok() ? img->total : image::FloatImage();
}

// Other devices filter textures with fewer sub-texel bits than lavapipe (Vulkan's minimum is 4),
// which moves these smooth images by up to ~0.1 %: 2e-3 relative RMSE.
constexpr double kParticleGoldenRelativeRmse = 2e-3;

double meanOver(const image::FloatImage& img, int x0, int y0, int x1, int y1) {
  double s = 0;
  int n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x, ++n) s += img.pixel(x, y)[0];
  return s / n;
}

TEST(GoldenParticle, FrontAndBackLitSpheres) {
  const glm::dvec3 front(0.3, 0.4, 1.0), back(0.15, 0.3, -1.0);
  for (double thickness : {2.0, 10.0, 40.0}) {  // optical thickness 2 R sigma, R = 1
    const double sigma = thickness / 2.0;
    const std::string t = std::to_string(int(thickness));
    const image::FloatImage lit = renderParticle(sigma, front), backLit = renderParticle(sigma, back);
    ASSERT_FALSE(lit.empty());
    checkGolden("particle_tau" + t + "_front", lit, kParticleGoldenRelativeRmse);
    checkGolden("particle_tau" + t + "_back", backLit, kParticleGoldenRelativeRmse);
    for (float v : lit.rgba) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
    if (thickness >= 10.0) {
      // Bright on the sun side: the quadrant towards the sun (upper right) outshines the opposite.
      EXPECT_GT(meanOver(lit, 56, 16, 72, 32), 1.05 * meanOver(lit, 24, 64, 40, 80)) << t;
    }
    if (thickness >= 40.0) {
      // Back-lit and thick: a silver lining, the rim towards the sun brighter than the centre.
      EXPECT_GT(meanOver(backLit, 60, 14, 66, 20), 2.0 * meanOver(backLit, 44, 44, 52, 52)) << t;
    }
  }
}
// ---- the cloud frame
TEST(GoldenClouds, WeatherMap) {
  // Stripes 4 km wide running north-south, every other one covered.
  image::FloatImage map(64, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 64; ++x) {
      float* p = map.pixel(x, y);
      p[0] = p[1] = p[2] = (x / 8) % 2 == 0 ? 1.0f : 0.0f;
      p[3] = 1.0f;
    }
  image::ToneMapSettings t;
  t.curve = image::ToneCurve::Linear;
  t.dither = false;
  auto png = image::encodePng(map, t, {});
  ASSERT_TRUE(png.ok());
  RenderRequest req = loadScene("clouds_midday");
  req.camera.heading_deg = 90.0;  // looking east, across the stripes
  req.clouds.coverage = 0.6;
  req.clouds.weather_map_png_base64 = base64Encode(*png);
  req.clouds.weather_map_extent_m = {32000.0, 32000.0};
  const image::FloatImage img = render(req);
  ASSERT_FALSE(img.empty());
  checkGolden("clouds_weathermap", img);
}

TEST(GoldenClouds, VolumeAwareAndAlphaBlending) {
  // The midday scene's golden is volume-aware; the same scene with plain alpha blending has its
  // own, and the two differ where particles overlap (the switch switches).
  RenderRequest req = loadScene("clouds_midday");
  req.clouds.blending = "alpha";
  const image::FloatImage alpha = render(req);
  ASSERT_FALSE(alpha.empty());
  checkGolden("clouds_midday_alpha", alpha);
  req.clouds.blending = "volume";
  const image::FloatImage volume = render(req);
  auto m = image::compare(clamped(alpha), clamped(volume));
  ASSERT_TRUE(m.ok());
  EXPECT_GT(m->relativeRmse, 20.0 * kGoldenRelativeRmse);
}

TEST(GoldenClouds, PortableComputePathMatchesTheRasterOrderGolden) {
  // The compute path (tile lists, one invocation per pixel) runs the same shading and merge as
  // the raster-order path; only the view ray is formed differently (camera basis vs the
  // interpolated box position), so they agree to float rounding, far inside the golden bound.
  RendererOptions o = goldenRendererOptions();
  o.cloudBlendPath = clouds::BlendPath::Compute;
  auto r = Renderer::create(o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto out = (*r)->render(loadScene("clouds_midday"));
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_EQ((*r)->cloudBlendPath(), clouds::BlendPath::Compute);
  test::expectNoValidationMessages((*r)->context());
  checkGolden("clouds_midday", out->image);
}

TEST(PassTiming, SerialPassesRenderTheSameBytesAndEachGetsItsTime) {
  // Serial timing submits every pass on its own (vk/timer.hpp): the passes must still run in
  // order and see each other's writes, so the image is the timestamp path's to the bit, with no
  // validation message; and every device pass of the cloud frame is listed with its own time.
  RendererOptions o = goldenRendererOptions();
  o.passTiming = vk::PassTiming::Serial;
  auto r = Renderer::create(o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->passTiming(), vk::PassTiming::Serial);
  const RenderRequest req = loadScene("clouds_midday");
  auto serial = (*r)->render(req);
  ASSERT_TRUE(serial.ok()) << serial.error().message;
  test::expectNoValidationMessages((*r)->context());
  const image::FloatImage reference = render(req);
  ASSERT_EQ(serial->image.rgba.size(), reference.rgba.size());
  EXPECT_EQ(std::memcmp(serial->image.rgba.data(), reference.rgba.data(), reference.rgba.size() * sizeof(float)), 0);
  std::vector<std::string> device;
  double sum_ms = 0.0, wall_ms = -1.0;
  for (const auto& p : serial->passes) {
    if (p.name == "wall.device") wall_ms = p.ms;
    if (p.name.rfind("cpu.", 0) == 0 || p.name.rfind("wall.", 0) == 0) continue;
    device.push_back(p.name);
    EXPECT_GT(p.ms, 0.0) << p.name;
    sum_ms += p.ms;
  }
  const std::vector<std::string> expected = {"atmosphere.skyview", "atmosphere.aerial", "clouds.light+cull", "clouds.particles",
                                             "clouds.resolve", "clouds.shafts+flat", "clouds.composite"};
  EXPECT_EQ(device, expected);
  // The passes' submissions lie inside the frame's submission as the host timed it.
  EXPECT_LE(sum_ms, wall_ms);
}

// Temporal stability: how much of the image changes between two renders, away from cloud edges
// (where any motion moves a sharp transition across pixels). Relative luminance change per pixel;
// a pixel counts as an edge when, in either image, its 3x3 neighbourhood spans more than
// kEdgeContrast of its own luminance.
struct Stability {
  double p99 = 0.0, max = 0.0;
  int compared = 0;
};
constexpr double kEdgeContrast = 0.1;
Stability stability(const image::FloatImage& a, const image::FloatImage& b) {
  auto edge = [](const image::FloatImage& img, int x, int y) {
    double lo = 1e30, hi = 0.0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double l = luminance(at(img, std::clamp(x + dx, 0, img.width - 1), std::clamp(y + dy, 0, img.height - 1)));
        lo = std::min(lo, l), hi = std::max(hi, l);
      }
    return hi - lo > kEdgeContrast * luminance(at(img, x, y));
  };
  std::vector<double> change;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      if (edge(a, x, y) || edge(b, x, y)) continue;
      const double la = luminance(at(a, x, y)), lb = luminance(at(b, x, y));
      change.push_back(std::abs(la - lb) / std::max(la, 1e-6));
    }
  Stability s;
  s.compared = int(change.size());
  if (change.empty()) return s;
  std::sort(change.begin(), change.end());
  s.p99 = change[size_t(0.99 * (change.size() - 1))];
  s.max = change.back();
  return s;
}
// Bounds for a 1 m camera move or 0.2 s of 5 m/s wind (1 m of drift) on clouds_midday at
// 320x180. Measured: p99 0.0021 / max 0.0105 for the move, 0.0007 / 0.004 for the time step,
// and at most 0.0021 / 0.047 for 1 m steps across the ring snaps; a hard cut instead of the
// ring cross-fade gives max 0.24-0.63 there (p99 up to 0.0084).
constexpr double kStableP99 = 0.005, kStableMax = 0.1;

TEST(GoldenClouds, TemporalStability) {
  RenderRequest base = loadScene("clouds_midday");
  base.output.width = 320;
  base.output.height = 180;
  const image::FloatImage ref = render(base);
  auto check = [&](const RenderRequest& moved, const std::string& what) {
    const Stability s = stability(ref, render(moved));
    std::printf("%-44s relative change p99 %.4f, max %.4f over %d pixels\n", what.c_str(), s.p99, s.max, s.compared);
    EXPECT_GT(s.compared, base.output.width * base.output.height / 2) << what;
    EXPECT_LT(s.p99, kStableP99) << what;
    EXPECT_LT(s.max, kStableMax) << what;
  };
  RenderRequest r = base;
  r.camera.position_m.x += 1.0;
  check(r, "camera 1 m east");
  r = base;
  r.clouds.time_s += 0.2;
  check(r, "time + 0.2 s");
  // 1 m steps across the points where the rings' grids snap (ring k every 2^(k+1) x 300 m,
  // offset by half a step): the hand-over cross-fades, so these steps are no worse.
  for (double snap : {300.0, 600.0, 1200.0}) {
    RenderRequest a = base, b = base;
    a.camera.position_m.x = snap - 0.5;
    b.camera.position_m.x = snap + 0.5;
    const Stability s = stability(render(a), render(b));
    std::printf("%-44s relative change p99 %.4f, max %.4f over %d pixels\n",
                ("1 m across the snap at x = " + std::to_string(int(snap)) + " m").c_str(), s.p99, s.max, s.compared);
    EXPECT_LT(s.p99, kStableP99) << snap;
    EXPECT_LT(s.max, kStableMax) << snap;
  }
}

TEST(GoldenClouds, LightShaftsOnlyTakeLightAway) {
  // The clouds' shadow in the air removes in-scatter, never adds it: with shafts every pixel is
  // at most as bright as without (this holds by construction of the removal, non-negative and
  // capped; the check guards the composite's arithmetic), and, the part that can fail if the
  // shafts stop working, the shaded air of the back-lit scene is measurably darker.
  RenderRequest req = loadScene("clouds_backlit");
  const image::FloatImage with = render(req);
  req.clouds.light_shafts = false;
  const image::FloatImage without = render(req);
  ASSERT_FALSE(with.empty());
  double sumWith = 0.0, sumWithout = 0.0;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const double a = luminance(at(with, x, y)), b = luminance(at(without, x, y));
      EXPECT_LE(a, b * (1.0 + 1e-3) + 1e-6) << x << ", " << y;
      sumWith += a, sumWithout += b;
    }
  EXPECT_LT(sumWith, 0.998 * sumWithout);  // measured: 0.5 % darker
  std::printf("light shafts: the back-lit scene is %.1f %% darker\n", 100.0 * (1.0 - sumWith / sumWithout));
}

// The distant flat layer goes on to its limb in every direction. Seen from 10 km up, the layer
// (a shell at its middle altitude) meets the sky 2.9 degrees below the horizontal, ~320 km away,
// twice as far as the coverage texture reaches (4 cut-offs); beyond the texture it has the
// texture's mean coverage (clouds/shafts.comp). In a vacuum (black sky) the layer's top edge, the
// first row from the top at half the layer's brightness below it, must lie within kLimbRows of
// the limb's row in every column. Before, the layer ended at the texture's square edge: its top
// edge ran in steps up to 7.5 rows below the limb (at this 20-degree field of view, 12 rows per
// degree); now 1.3.
TEST(GoldenClouds, TheDistantLayerReachesItsLimb) {
  constexpr double kLimbRows = 2.5;  // the 1/4-resolution layer's bilinear ramp is 4 rows wide
  RenderRequest req = loadScene("clouds_above");
  req.camera.position_m = {0.0, 10000.0, 0.0};
  req.camera.pitch_deg = -3.0;
  req.camera.vfov_deg = 20.0;
  req.output.width = 320;
  req.output.height = 240;
  req.atmosphere.rayleighDensityScale = req.atmosphere.mieDensityScale = req.atmosphere.ozoneDensityScale = 0.0;
  req.atmosphere.groundAlbedo = 0.0;
  const image::FloatImage img = render(req);
  ASSERT_FALSE(img.empty());
  const double R = req.atmosphere.planetRadius_m;
  const double layer_m = req.clouds.base_altitude_m + 0.5 * req.clouds.thickness_m;
  const double depression = std::acos((R + layer_m) / (R + req.camera.position_m.y));
  // The camera looks north (-Z), pitched down; rows and columns at the pixel centres.
  const double pitch = req.camera.pitch_deg * std::acos(-1.0) / 180.0;
  const double tanY = std::tan(0.5 * req.camera.vfov_deg * std::acos(-1.0) / 180.0), tanX = tanY * img.width / img.height;
  const glm::dvec3 forward(0.0, std::sin(pitch), -std::cos(pitch)), right(1.0, 0.0, 0.0), up = glm::cross(right, forward);
  double worst = 0.0;
  for (int x = 0; x < img.width; ++x) {
    const double ndcX = (x + 0.5) / img.width * 2.0 - 1.0;
    // The limb's row: where the ray's depression below the horizontal reaches the limb's.
    double limbRow = -1.0;
    for (int y = 0; y + 1 < img.height && limbRow < 0.0; ++y) {
      auto dep = [&](double row) {
        const double ndcY = 1.0 - (row + 0.5) / img.height * 2.0;
        const glm::dvec3 d = glm::normalize(forward + right * (ndcX * tanX) + up * (ndcY * tanY));
        return -std::asin(d.y);
      };
      if (dep(y) <= depression && dep(y + 1) > depression) limbRow = y + (depression - dep(y)) / (dep(y + 1) - dep(y));
    }
    ASSERT_GE(limbRow, 0.0) << "the limb is in the frame";
    const double below = luminance(at(img, x, std::min(int(limbRow) + 8, img.height - 1)));
    ASSERT_GT(below, 0.0) << "the layer below its limb, column " << x;
    int edge = 0;
    while (edge < img.height && luminance(at(img, x, edge)) < 0.5 * below) ++edge;
    // The half-brightness row of the layer's ramp against the limb's (both at pixel centres).
    worst = std::max(worst, std::abs(edge - 0.5 - limbRow));
  }
  std::printf("the distant layer's top edge: at most %.2f rows from its limb\n", worst);
  EXPECT_LT(worst, kLimbRows);
}

TEST(GoldenClouds, TheDefaultSceneIsACumulusSky) {
  // {} renders clouds: flat bases darker than the sunlit sky around them, tops brighter, seen
  // through the haze (the upper frame has clouds, the horizon row is hazier than the zenith row).
  RenderRequest req = loadScene("default");
  EXPECT_GT(req.clouds.coverage, 0.0);
  const image::FloatImage img = render(req);
  ASSERT_FALSE(img.empty());
  checkGolden("default_clouds", img);
  RenderRequest clear = req;
  clear.clouds.coverage = 0.0;
  const image::FloatImage sky = render(clear);
  int brighter = 0, darker = 0;
  for (int y = 0; y < kHeight / 2; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const double c = luminance(at(img, x, y)), b = luminance(at(sky, x, y));
      if (c > 1.3 * b) ++brighter;
      if (c < 0.9 * b) ++darker;
    }
  EXPECT_GT(brighter, kWidth * kHeight / 20) << "sunlit cloud sides and tops brighter than the sky";
  EXPECT_GT(darker, kWidth * kHeight / 200) << "shaded bases darker than the sky";
}

// Seen from below, a wide cloud's base is lit per unit area by mu0 of the sunlight that a
// column across the beam gets (lib/diffusion.glsl, slabExitFactor), its sunlit edges by the light
// they scatter: over the cloud pixels of the default frame's upper half, the brightest 10 % must
// be at least kEdgesOverBases times the darkest 10 %. Measured 5.89 (7.07 without the diffusion;
// 5.87 with the shader's exit factor set to 1: since the diffusing light leaves through the
// cloud's sides, the bases take little of it, and CloudTopsSeenFromAboveAreWhiteAgainstTheGround's
// upper bound catches a shader that drops column.w; the bound still catches direct sunlight of
// one value per particle, 2.40 below). Before the lateral leak: 5.41, 3.63 with the
// exit factor 1, 7.77 without the diffusion; 3.69 before the sun depth map counted the particles overlapping a
// particle, whose bodies were then lit through them, 3.51 of that without the exit factor).
// (4.18 with the light diffusing through the cloud taking the walk's columns, per particle, whose
// bases were darker and patchy; 2.40 while the direct sunlight was one value per particle,
// before the sun depth map lit the sunlit sides per pixel; 2.77 while the outline's eroded rim kept its
// chord's whole single scattering, which made the brightest pixels. The renders are the same
// bytes on every run.)
// LightOcclusion.StoresTheExitFactorOfEachParticle and Diffusion.ObliqueSlabMatchesMonteCarlo
// check the factor on the CPU.
TEST(GoldenClouds, WideCloudsHaveDarkerBasesThanSunlitEdges) {
  constexpr double kEdgesOverBases = 4.5;
  RenderRequest req = loadScene("default");
  const image::FloatImage img = render(req);
  RenderRequest clear = req;
  clear.clouds.coverage = 0.0;
  const image::FloatImage sky = render(clear);
  std::vector<double> cloud;
  for (int y = 0; y < kHeight / 2; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const double c = luminance(at(img, x, y));
      if (c > 1.5 * luminance(at(sky, x, y))) cloud.push_back(c);
    }
  ASSERT_GT(cloud.size(), size_t(kWidth * kHeight / 10));
  std::sort(cloud.begin(), cloud.end());
  const double bases = cloud[cloud.size() / 10], edges = cloud[cloud.size() - 1 - cloud.size() / 10];
  std::printf("cloud pixels %zu: brightest 10 %% %.3f, darkest 10 %% %.3f, ratio %.2f\n", cloud.size(), edges, bases, edges / bases);
  EXPECT_GT(edges, kEdgesOverBases * bases);
}

// Back-lit clouds glow where the sunlight reaches them: forward scattering (the phase function's
// peak) makes the clouds around the sun brighter than those far from it. clouds_backlit (sun 14
// degrees up, in the view): the median luminance of the cloud pixels within 0.12 of the image's
// width of the sun over that of the cloud pixels beyond 0.3 of it. Measured 4.86 (4.84 before
// the far sun depth map; 4.03 without the exit factor, 6.04 without the diffusion; before the lateral leak 3.37, 3.75 before the
// sun depth map counted the particles overlapping a particle: the bodies near the sun, lit through
// their neighbours, were brighter than the reference has them; 2.47 without the exit factor, 5.37
// without the diffusion)); 2.14 while the
// direct sunlight was one value per particle (5bef148), from its centre, which at this sun
// lies 45-110 optical depths deep in most clouds (the per-pixel sun depth map,
// shaders/lib/sun_depth.glsl, reaches the sunlit sides).
TEST(GoldenClouds, BackLitCloudsGlowNearTheSun) {
  constexpr double kNearOverFar = 3.0;
  const RenderRequest req = loadScene("clouds_backlit");
  const image::FloatImage img = render(req);
  RenderRequest clear = req;
  clear.clouds.coverage = 0.0;
  const image::FloatImage sky = render(clear);
  ASSERT_FALSE(img.empty());
  int sunX = 0, sunY = 0;
  for (int y = 0; y < kHeight / 2; ++y)
    for (int x = 0; x < kWidth; ++x)
      if (luminance(at(sky, x, y)) > luminance(at(sky, sunX, sunY))) sunX = x, sunY = y;
  std::vector<double> near, far;
  for (int y = 0; y < kHeight * 52 / 100; ++y)  // above the horizon
    for (int x = 0; x < kWidth; ++x) {
      const double c = luminance(at(img, x, y)), s = luminance(at(sky, x, y));
      if (std::abs(c - s) <= 0.05 * s) continue;  // no cloud
      const double r = std::hypot(double(x - sunX), double(y - sunY)) / kWidth;
      if (r < 0.12) near.push_back(c);
      if (r > 0.3) far.push_back(c);
    }
  ASSERT_GT(near.size(), 100u);
  ASSERT_GT(far.size(), 1000u);
  std::nth_element(near.begin(), near.begin() + near.size() / 2, near.end());
  std::nth_element(far.begin(), far.begin() + far.size() / 2, far.end());
  const double nearMedian = near[near.size() / 2], farMedian = far[far.size() / 2];
  std::printf("back-lit: sun at (%d, %d), clouds near it %.4f (%zu px), far from it %.4f (%zu px), ratio %.2f\n", sunX, sunY, nearMedian,
              near.size(), farMedian, far.size(), nearMedian / farMedian);
  EXPECT_GT(nearMedian, kNearOverFar * farMedian);
}

TEST(GoldenClouds, CloudTopsSeenFromAboveAreWhiteAgainstTheGround) {
  // Thick cumulus tops reflect most of the sunlight (a slab of vertical optical depth ~36 at the
  // sun's 35 degrees reflects ~0.8 of what reaches a unit of its area, Diffusion.Oblique...), the
  // ground (albedo 0.3) gets the same per unit area: seen from above through the haze, the
  // brightest 5 % of the lower half of the frame (tops) must be at least kTopsOverGround times
  // the median of the same pixels with no clouds, and at most kTopsOverGroundMax times: a thick
  // top reflects ~0.8 of the light per unit area, the ground 0.3, ~2.7 x before the haze.
  // Measured 2.31 (2.30 before the far sun depth map; 1.49 without the diffusion, 3.31 with the
  // diffuse light per unit area across the beam, the exit factor 1). Before the lateral leak 2.44 (3.59 without the exit factor).
  // Before the sun depth map counted the particles overlapping a
  // particle: 2.34; without the light diffusing through the cloud 1.72, with the diffusion's columns from the walk (per particle, through its
  // centre) rather than the sun depth map (through the pixel's point) 1.91, so the bound sits above
  // both; with the diffuse light taken per unit area across the beam instead of the cloud's (no
  // slabExitFactor) 3.19. While the direct sunlight was one
  // value per particle the tops' came mostly through the diffusion (2.24; 1.06 without it, 3.39
  // without the factor): a top particle's centre lies deep in its cloud, so the walk left it
  // little direct light, which the sun depth map now gives per pixel at the lit surface, and the
  // diffusion gives that part up (cloudDiffuseFluxes).
  constexpr double kTopsOverGround = 2.12, kTopsOverGroundMax = 2.8;
  RenderRequest req = loadScene("clouds_above");
  const image::FloatImage img = render(req);
  ASSERT_FALSE(img.empty());
  req.clouds.coverage = 0.0;
  const image::FloatImage clear = render(req);
  std::vector<double> lum, ground;
  for (int y = kHeight / 2; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      lum.push_back(luminance(at(img, x, y)));
      ground.push_back(luminance(at(clear, x, y)));
    }
  std::sort(lum.begin(), lum.end());
  std::sort(ground.begin(), ground.end());
  const double tops = lum[lum.size() - 1 - lum.size() / 20], median = ground[ground.size() / 2];
  std::printf("seen from above: tops %.3f, the ground without clouds %.3f, ratio %.2f\n", tops, median, tops / median);
  EXPECT_GT(tops, kTopsOverGround * median) << "tops " << tops << ", ground " << median;
  EXPECT_LT(tops, kTopsOverGroundMax * median) << "tops " << tops << ", ground " << median;
}

// The light as a whole against the Monte Carlo reference of the same particles
// (clouds/reference.hpp, cumulus reference): both lit by the sun alone in a vacuum (the air's
// densities and the ground's albedo 0), luminance over the pixels the reference has cloud in,
// each image smoothed over 3 x 3 pixels (the particles are drawn at half resolution). Three
// measures per scene: the correlation of the two; the render's mean over the reference's in the
// reference's darkest quarter of cloud pixels (the bodies the sun does not reach), chosen in one
// estimate and measured in the other; and the render's mean over the reference's, within
// kMeanBand (correlation and the dark ratio would not see the whole frame darkened). The mean is
// below 1 because the outline's billows (lib/silhouette.glsl), the shading's alone, take 30 % of
// each particle's disc and with it the brightest rims. Measured at 160 x 90, two estimates of 16
// samples per pixel: back-lit correlation 0.732, darkest quarter 0.76 x, mean 0.54 x; default
// 0.851, 0.86 x, 0.60 x; low sun 0.600, 1.03 x, 0.61 x. Before the diffusing light left through
// the cloud's sides (lateralLeakRate) and while each outline took the light of its particle's
// brightest point (clouds/shading.glsl): back-lit 0.637, 1.47 x, 0.68 x; default 0.767, 1.75 x,
// 0.82 x; low sun 0.544, 2.32 x, 0.83 x. Overcast (its layer reaching the horizon): 0.377, 1.00 x,
// 0.75 x; before the far sun depth map (sunDepthCascade), which the particles beyond 8 km now
// take their light from: 0.191, 1.35 x, 0.91 x. The
// bounds sit between, the correlations' with room for the reference's noise (~0.03 from one
// seed to another).
TEST(GoldenClouds, LightFollowsTheMonteCarloReference) {
  constexpr double kMeanBand[2] = {0.45, 1.6};
  struct Bound {
    const char* scene;
    double minCorrelation, darkRatio[2];
  };
  const lut::DensityVolume volume = lut::makeDensityVolume(lut::CloudLutSettings{}.particle);
  for (const Bound b : {Bound{"clouds_backlit", 0.69, {0.45, 1.1}}, Bound{"default", 0.8, {0.55, 1.25}},
                        Bound{"clouds_low_sun", 0.57, {0.5, 1.6}}, Bound{"clouds_overcast", 0.3, {0.7, 1.2}}}) {
    RenderRequest req = loadScene(b.scene);
    req.atmosphere.rayleighDensityScale = req.atmosphere.mieDensityScale = req.atmosphere.ozoneDensityScale = 0.0;
    req.atmosphere.groundAlbedo = 0.0;
    const image::FloatImage img = render(req);
    ASSERT_FALSE(img.empty());
    // Two independent estimates (16 samples per pixel each): the pixels are chosen by one and
    // measured in the other, both ways, so that the reference's noise does not pick its own
    // darkest pixels (with one estimate its darkest quarter read 1.5-2 x darker than it is).
    clouds::FieldReferenceImage refs[2];
    for (int k = 0; k < 2; ++k) {
      clouds::FieldReferenceSettings settings;
      settings.samplesPerPixel = 16;
      settings.seed = uint64_t(k + 1);
      settings.density = &volume;
      auto traced = Renderer::cloudReference(req, settings);
      ASSERT_TRUE(traced.ok()) << traced.error().message;
      refs[k] = traced.value();
    }
    // Luminance per unit irradiance (the render's sunlight is the solar irradiance's), smoothed.
    const double sunLuminance = luminance(glm::dvec3(atmosphere::kSolarIrradiance[0], atmosphere::kSolarIrradiance[1],
                                                     atmosphere::kSolarIrradiance[2]));
    const size_t pixels = size_t(kWidth) * kHeight;
    std::vector<double> rendered(pixels), reference[2] = {std::vector<double>(pixels), std::vector<double>(pixels)};
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        double r = 0.0, m[2] = {0.0, 0.0};
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = std::clamp(x + dx, 0, kWidth - 1), yy = std::clamp(y + dy, 0, kHeight - 1);
            const double l = luminance(at(img, xx, yy));
            r += l < 50.0 * sunLuminance ? l / sunLuminance : 0.0;  // not the sun's disc
            const size_t i = size_t(yy) * kWidth + size_t(xx);
            for (int k = 0; k < 2; ++k) m[k] += double(refs[k].single[i]) + double(refs[k].multiple[i]);
            ++n;
          }
        const size_t i = size_t(y) * kWidth + size_t(x);
        rendered[i] = r / n;
        for (int k = 0; k < 2; ++k) reference[k][i] = m[k] / n;
      }
    auto both = [&](size_t i) { return 0.5 * (reference[0][i] + reference[1][i]); };
    double brightest = 0.0;
    for (size_t i = 0; i < pixels; ++i) brightest = std::max(brightest, both(i));
    std::vector<size_t> cloud;
    for (size_t i = 0; i < pixels; ++i)
      if (both(i) > 0.004 * brightest) cloud.push_back(i);
    ASSERT_GT(cloud.size(), size_t(kWidth * kHeight / 20)) << b.scene;
    double sr = 0, sm = 0, srr = 0, smm = 0, srm = 0;
    for (size_t i : cloud) {
      const double r = both(i), m = rendered[i];
      sr += r, sm += m, srr += r * r, smm += m * m, srm += r * m;
    }
    const double n = double(cloud.size());
    const double correlation = (srm / n - sr / n * sm / n) / std::sqrt((srr / n - sr / n * sr / n) * (smm / n - sm / n * sm / n));
    double dark = 0.0;
    for (int k = 0; k < 2; ++k) {
      // The selecting estimate's own cloud pixels: the mask must not see the measuring one.
      std::vector<size_t> order;
      for (size_t i = 0; i < pixels; ++i)
        if (reference[k][i] > 0.004 * brightest) order.push_back(i);
      std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t c) { return reference[k][a] < reference[k][c]; });
      double darkRef = 0.0, darkRender = 0.0;
      for (size_t q = 0; q < order.size() / 4; ++q) darkRef += reference[1 - k][order[q]], darkRender += rendered[order[q]];
      dark += 0.5 * darkRender / darkRef;
    }
    std::printf("%s against the reference: %zu cloud pixels, correlation %.3f, darkest quarter %.2f x the reference's, all %.2f x\n",
                b.scene, cloud.size(), correlation, dark, sm / sr);
    EXPECT_GT(correlation, b.minCorrelation) << b.scene;
    EXPECT_GT(dark, b.darkRatio[0]) << b.scene;
    EXPECT_LT(dark, b.darkRatio[1]) << b.scene;
    // Neither measure sees the whole frame too dark: the mean within a band around the reference's.
    EXPECT_GT(sm / sr, kMeanBand[0]) << b.scene;
    EXPECT_LT(sm / sr, kMeanBand[1]) << b.scene;
  }
}

TEST(GoldenClouds, CumulusLayer) {
  for (const std::string name :
       {"clouds_noon", "clouds_midday", "clouds_low_sun", "clouds_backlit", "clouds_above", "clouds_inside", "clouds_overcast", "clouds_sparse"}) {
    const RenderRequest req = loadScene(name);
    const image::FloatImage img = render(req);
    ASSERT_FALSE(img.empty());
    EXPECT_GT(renderer().lastParticleCount(), 100u);
    checkGolden(name, img);
    for (float v : img.rgba) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
    // Clouds are there: the same scene without them differs over a good part of the sky.
    RenderRequest clear = req;
    clear.clouds.coverage = 0.0;
    const image::FloatImage sky = render(clear);
    int changed = 0;
    for (int y = 0; y < kHeight / 2; ++y)
      for (int x = 0; x < kWidth; ++x)
        if (std::abs(luminance(at(img, x, y)) - luminance(at(sky, x, y))) > 0.05 * luminance(at(sky, x, y))) ++changed;
    EXPECT_GT(changed, kWidth * kHeight / 20) << name;
    if (name == "clouds_inside") {
      // The scene really puts the camera inside a particle (the case the original method left out).
      auto cs = Renderer::cloudSettings(req);
      ASSERT_TRUE(cs.ok());
      bool inside = false;
      for (const auto& p : clouds::buildParticles(*cs, req.camera.position_m)) {
        const glm::dvec3 rel = -glm::dvec3(glm::vec3(p.centre_m));
        const glm::dvec3 q(glm::dot(rel, glm::dvec3(glm::vec3(p.axisX))) / p.axisX.w,
                           glm::dot(rel, glm::dvec3(glm::vec3(p.axisY))) / p.axisY.w,
                           glm::dot(rel, glm::dvec3(glm::vec3(p.axisZ))) / p.axisZ.w);
        inside = inside || glm::dot(q, q) < 1.0;
      }
      EXPECT_TRUE(inside) << "the camera of clouds_inside is not inside any particle";
    }
    // Same request, same bytes, also with clouds.
    const image::FloatImage again = render(req);
    EXPECT_EQ(std::memcmp(again.rgba.data(), img.rgba.data(), img.rgba.size() * sizeof(float)), 0);
  }
}


// ---- environment maps (camera.kind cubemap and equirect)

// Relative difference of two pixels' luminance.
double relativeDifference(const glm::dvec3& a, const glm::dvec3& b) {
  const double la = luminance(a), lb = luminance(b);
  return std::abs(la - lb) / std::max(0.5 * (la + lb), 1e-6);
}

struct SeamStats {
  double acrossSeams = 0.0;  // mean relative difference of the pixel pairs a seam separates
  double alongside = 0.0;    // the same for neighbouring pairs that no seam separates
  int seamPairs = 0;
};

// A cube strip's seams: every border pixel of a face lies on a cube edge, in the same direction
// as a border pixel of the adjacent face, so the two should agree; compare their difference with
// the difference between each border pixel and its inward neighbour.
SeamStats cubeSeams(const image::FloatImage& strip) {
  const int n = strip.width;
  SeamStats s;
  int alongsidePairs = 0;
  for (int f = 0; f < env::kFaceCount; ++f)
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        if (c != 0 && c != n - 1 && r != 0 && r != n - 1) continue;
        const glm::dvec3 d = env::faceDirection(env::Face(f), c, r, n);
        const glm::dvec3 here = at(strip, c, f * n + r);
        for (int g = 0; g < env::kFaceCount; ++g) {
          if (g == f) continue;
          const env::FaceFrame fr = env::faceFrame(env::Face(g));
          const double depth = glm::dot(d, fr.forward);
          if (depth <= 0.0) continue;
          const double sc = glm::dot(d, fr.right) / depth, sr = -glm::dot(d, fr.up) / depth;
          if (std::abs(sc) > 1.0 + 1e-9 || std::abs(sr) > 1.0 + 1e-9) continue;
          const int gc = int(std::lround((sc + 1.0) * 0.5 * (n - 1))), gr = int(std::lround((sr + 1.0) * 0.5 * (n - 1)));
          s.acrossSeams += relativeDifference(here, at(strip, gc, g * n + gr));
          ++s.seamPairs;
        }
        const int ic = c == 0 ? 1 : c == n - 1 ? n - 2 : c, ir = r == 0 ? 1 : r == n - 1 ? n - 2 : r;
        s.alongside += relativeDifference(here, at(strip, ic, f * n + ir));
        ++alongsidePairs;
      }
  s.acrossSeams /= std::max(s.seamPairs, 1);
  s.alongside /= std::max(alongsidePairs, 1);
  return s;
}

// A panorama's seams: horizontally or vertically adjacent pixels whose centres fall on different
// cube faces, against adjacent pairs on one face in the same rows.
SeamStats panoramaSeams(const image::FloatImage& pano, int faceSize) {
  SeamStats s;
  int alongsidePairs = 0;
  auto faceOf = [&](int x, int y) { return env::facePosition(env::latLongDirection(x, y, pano.width, pano.height), faceSize).face; };
  for (int y = 1; y + 1 < pano.height; ++y)
    for (int x = 0; x + 1 < pano.width; ++x)
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
        const double diff = relativeDifference(at(pano, x, y), at(pano, x + dx, y + dy));
        if (faceOf(x, y) != faceOf(x + dx, y + dy)) {
          s.acrossSeams += diff;
          ++s.seamPairs;
        } else {
          s.alongside += diff;
          ++alongsidePairs;
        }
      }
  s.acrossSeams /= std::max(s.seamPairs, 1);
  s.alongside /= std::max(alongsidePairs, 1);
  return s;
}

// Means of k x k pixel blocks (sides divisible by k).
image::FloatImage blockMean(const image::FloatImage& img, int k) {
  image::FloatImage out(img.width / k, img.height / k);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 4; ++c) out.pixel(x / k, y / k)[c] += img.pixel(x, y)[c] / float(k * k);
  return out;
}

RenderRequest environmentScene(const std::string& kind, int width) {
  RenderRequest req = loadScene("default");
  req.camera.kind = kind;
  req.output.width = width;
  req.output.height = kind == "cubemap" ? 6 * width : width / 2;
  return req;
}

// The envmap attribute of the EXR file the request gets.
image::ExrEnvmap envmapOfFile(const RenderRequest& req, const image::FloatImage& img) {
  auto file = encodeOutput(req, img, OutputFormat::Exr);
  image::ExrEnvmap envmap = image::ExrEnvmap::None;
  EXPECT_TRUE(file.ok() && image::decodeExr(*file, nullptr, &envmap).ok());
  return envmap;
}

TEST(GoldenEnvironment, CubeMapOfTheDefaultScene) {
  const RenderRequest req = environmentScene("cubemap", 64);
  const image::FloatImage strip = render(req);
  ASSERT_EQ(strip.width, 64);
  ASSERT_EQ(strip.height, 384);
  checkGolden("cubemap_default", strip);
  // The seams on 128-pixel faces: the faces' clouds are drawn at half resolution on grids that do
  // not line up across an edge, so the two pixels of one direction differ by a little
  // interpolation error, which at 64 pixels (32 particle-pass pixels a face) moved with every
  // change of the clouds' light (0.53, 0.73, 0.78 of the neighbour difference). Measured 0.49
  // at 128 pixels and 0.38 at 256 (0.48 and 0.33 before the lateral leak); a face turned or
  // mirrored gives more than 1; the bound is a third above the measurement.
  constexpr int kSeamFace = 128;
  const SeamStats seams = cubeSeams(render(environmentScene("cubemap", kSeamFace)));
  std::printf("cube map seams: %d edge pairs differ by %.4f on average, neighbours inside a face by %.4f\n",
              seams.seamPairs, seams.acrossSeams, seams.alongside);
  EXPECT_EQ(seams.seamPairs, 12 * kSeamFace * 2);  // 12 edges, each pixel paired both ways
  EXPECT_LT(seams.acrossSeams, 0.65 * seams.alongside);
  EXPECT_EQ(envmapOfFile(req, strip), image::ExrEnvmap::Cube);
}

TEST(GoldenEnvironment, PanoramaOfTheDefaultScene) {
  const RenderRequest req = environmentScene("equirect", 256);
  const image::FloatImage pano = render(req);
  ASSERT_EQ(pano.width, 256);
  ASSERT_EQ(pano.height, 128);
  checkGolden("equirect_default", pano);
  const SeamStats seams = panoramaSeams(pano, env::panoramaFaceSize(256));
  std::printf("panorama seams: %d pairs across face borders differ by %.4f on average, others by %.4f\n",
              seams.seamPairs, seams.acrossSeams, seams.alongside);
  EXPECT_GT(seams.seamPairs, 500);
  EXPECT_LT(seams.acrossSeams, 1.5 * seams.alongside);
  EXPECT_EQ(envmapOfFile(req, pano), image::ExrEnvmap::LatLong);
}

// The step hook may render other requests between the faces (the service serves waiting frames
// there): the cube map must come out the same, bit for bit, as the faces share host work that
// another request would otherwise displace.
TEST(GoldenEnvironment, FramesRenderedBetweenTheFacesChangeNothing) {
  const RenderRequest req = environmentScene("cubemap", 32);
  const image::FloatImage plain = render(req);
  const size_t plainParticles = renderer().lastParticleCount();
  ASSERT_GT(plainParticles, 0u);
  const RenderRequest other = loadScene("clouds_noon");
  int interleaved = 0;
  auto out = renderer().render(req, [&](int, int) {
    EXPECT_TRUE(renderer().render(other).ok());
    ++interleaved;
    return true;
  });
  ASSERT_TRUE(out.ok()) << out.error().message;
  test::expectNoValidationMessages(renderer().context());
  EXPECT_EQ(interleaved, 6);
  EXPECT_EQ(out->image.rgba, plain.rgba);
  EXPECT_EQ(renderer().lastParticleCount(), plainParticles);
}

// OpenEXR's own tool reads both layouts as we mean them: exrenvmap turns our panorama into a cube
// map, which must match the cube map we render of the same scene (a face turned, flipped or out of
// order would differ by the sky-to-cloud contrast, tens of per cent).
TEST(GoldenEnvironment, OpenExrsEnvmapToolAgreesWithOurCubeMap) {
  if (std::system("command -v exrenvmap > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "exrenvmap (Debian package openexr) is not installed";
  const std::filesystem::path out(CUMULUS_TEST_OUT_DIR);
  std::filesystem::create_directories(out);
  const RenderRequest pano = environmentScene("equirect", 512);
  const RenderRequest cube = environmentScene("cubemap", 64);
  for (const auto* r : {&pano, &cube}) {
    auto file = encodeOutput(*r, render(*r), OutputFormat::Exr);
    ASSERT_TRUE(file.ok());
    ASSERT_TRUE(writeFileAtomic(out / (r->camera.kind + ".exr"), *file).ok());
  }
  const std::string cmd = "exrenvmap -c -w 64 '" + (out / "equirect.exr").string() + "' '" +
                          (out / "equirect_to_cube.exr").string() + "' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto converted = image::readExr(out / "equirect_to_cube.exr");
  auto ours = image::readExr(out / "cubemap.exr");
  ASSERT_TRUE(converted.ok() && ours.ok());
  // exrenvmap blurs the panorama's small clouds; ours renders the faces directly, so they are
  // compared in 8 x 8 pixel block means: the large-scale layout (sky, horizon, ground, the sun's
  // side) is what a wrong face order, turn or mirror changes.
  auto m = image::compare(blockMean(clamped(*converted), 8), blockMean(clamped(*ours), 8));
  ASSERT_TRUE(m.ok()) << m.error().message;
  std::printf("exrenvmap's cube of our panorama vs our cube map, 8x8 block means: relative RMSE %.3g\n",
              m->relativeRmse);
  // Measured 0.044; the same with one face mirrored: 0.11.
  constexpr double kTwoResamplingsRelativeRmse = 0.07;
  EXPECT_LT(m->relativeRmse, kTwoResamplingsRelativeRmse);
}

}  // namespace
}  // namespace cumulus
