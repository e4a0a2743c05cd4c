// GPU atmosphere against the double-precision CPU reference, texel by texel, at reduced size;
// and the on-disk cache of the precomputed tables.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "atmosphere/atmosphere.hpp"
#include "atmosphere/reference_lib.hpp"
#include "common/geometry.hpp"
#include "gpu_fixture.hpp"

namespace cumulus::atmosphere {
namespace {

using test::gpu;

// Reduced sizes: every table keeps its parameterisation, the reference stays fast.
LutSizes reducedSizes() {
  LutSizes s;
  s.transmittance = {64, 16, 1};
  s.multiscatter = {16, 16, 1};
  s.irradiance = {16, 8, 1};
  s.skyView = {48, 28, 1};
  s.aerial = {8, 8, 8};
  return s;
}

// Tolerances: the GPU computes in float what the reference computes in double, with the same
// formulas, steps and texel fetches. Float keeps ~7 digits; accumulating 20-64 steps of
// exponentials (whose GPU precision Vulkan only bounds loosely) leaves ~1e-5..1e-4 relative.
// Optical depth: at texels next to the horizon tau grows like 1 / (mu - mu_horizon), so the
// float rounding of the texel's own mu (1e-7) moves tau by ~3e-4 (lavapipe: worst 3.1e-4);
// 1e-3 leaves room for other drivers. Scattering: lavapipe's worst is 1.8e-4 (irradiance);
// 2e-3 is 10x that.
constexpr double kTransmittanceTolerance = 1e-3;  // relative, on optical depth
constexpr double kScatteringTolerance = 2e-3;     // relative, on radiance / transfer
// Texels whose reference value is below this fraction of the table's maximum are compared in
// absolute terms against it (relative error of near-zero values says nothing).
constexpr double kNegligibleFraction = 1e-4;

struct Deviation {
  double worst = 0.0;
  int x = -1, y = -1, z = -1;
};

Deviation compareTables(const ref::Table& gpuTable, const ref::Table& reference, bool opticalDepth) {
  double maxRef = 0.0;
  for (const auto& v : reference.texels) maxRef = std::max({maxRef, v.x, v.y, v.z});
  Deviation d;
  for (int z = 0; z < reference.depth; ++z)
    for (int y = 0; y < reference.height; ++y)
      for (int x = 0; x < reference.width; ++x)
        for (int c = 0; c < 3; ++c) {
          const double g = gpuTable.at(x, y, z)[c], r = reference.at(x, y, z)[c];
          double e;
          if (opticalDepth) {
            // Compare -log T where T is not vanishingly small.
            if (r < 1e-6) e = std::abs(g - r) / 1e-6;
            else e = std::abs(std::log(std::max(g, 1e-30)) - std::log(r)) / std::max(1.0, -std::log(r)) ;
          } else {
            e = std::abs(g - r) / std::max(std::abs(r), kNegligibleFraction * maxRef);
          }
          if (e > d.worst) d = {e, x, y, z};
        }
  return d;
}

ref::Table readTable(const vk::Image& img) {
  auto bytes = img.readback(gpu());
  EXPECT_TRUE(bytes.ok());
  return ref::Table::fromRgba32f(*bytes, img.extent());
}

gpu::SkyFrameParams frameFor(double sunElevation_deg, double sunAzimuth_deg, double cameraY_m, int w, int h) {
  const CameraBasis b = cameraBasis(20.0, 5.0, 0.0);
  const double tanHalfV = std::tan(radians(60.0) / 2);
  gpu::SkyFrameParams f{};
  f.cameraPosition_m = glm::vec4(0.0f, float(cameraY_m), 0.0f, 1.0f);
  f.cameraForward = glm::vec4(glm::vec3(b.forward), 0.0f);
  f.cameraRight = glm::vec4(glm::vec3(b.right), 0.0f);
  f.cameraUp = glm::vec4(glm::vec3(b.up), 0.0f);
  f.sunDirection = glm::vec4(glm::vec3(directionFromAzimuthElevation(sunAzimuth_deg, sunElevation_deg)), 0.0f);
  f.projection = glm::vec4(float(tanHalfV * w / h), float(tanHalfV), float(w), float(h));
  f.aerial = glm::vec4(32000.0f, 0.0f, 0.0f, 0.0f);
  return f;
}

class AtmosphereGpu : public test::GpuTest {
 protected:
  void SetUp() override {
    GpuTest::SetUp();
    auto a = Atmosphere::create(gpu(), reducedSizes());
    ASSERT_TRUE(a.ok()) << a.error().message;
    atm_ = std::move(a).value();
    params_ = toGpu(AtmosphereSettings{});
    auto rep = atm_->prepare(params_, nullptr);
    ASSERT_TRUE(rep.ok()) << rep.error().message;
    EXPECT_TRUE(rep->computed);
    EXPECT_EQ(rep->passes.size(), 3u);
    reference_ = ref::computePrecomputed(params_, reducedSizes());
  }
  std::unique_ptr<Atmosphere> atm_;
  gpu::AtmosphereParams params_{};
  ref::PrecomputedTables reference_;
};

TEST_F(AtmosphereGpu, TransmittanceMatchesReference) {
  const Deviation d = compareTables(readTable(atm_->transmittance()), reference_.transmittance, true);
  EXPECT_LT(d.worst, kTransmittanceTolerance) << "at texel " << d.x << "," << d.y;
  std::printf("transmittance: worst relative optical-depth error %.3g\n", d.worst);
}

TEST_F(AtmosphereGpu, MultipleScatteringMatchesReference) {
  const Deviation d = compareTables(readTable(atm_->multiscatter()), reference_.multiscatter, false);
  EXPECT_LT(d.worst, kScatteringTolerance) << "at texel " << d.x << "," << d.y;
  std::printf("multiscatter: worst relative error %.3g\n", d.worst);
}

TEST_F(AtmosphereGpu, IrradianceMatchesReference) {
  const Deviation d = compareTables(readTable(atm_->irradiance()), reference_.irradiance, false);
  EXPECT_LT(d.worst, kScatteringTolerance) << "at texel " << d.x << "," << d.y;
  std::printf("irradiance: worst relative error %.3g\n", d.worst);
}

TEST_F(AtmosphereGpu, PerFrameTablesAndSkyMatchReference) {
  struct Case { double sunElevation, sunAzimuth, cameraY; };
  for (const Case c : {Case{30.0, 30.0, 2.0}, Case{2.0, 200.0, 2.0}, Case{60.0, 100.0, 3000.0}}) {
    SCOPED_TRACE("sun " + std::to_string(c.sunElevation) + " camera y " + std::to_string(c.cameraY));
    const int w = 40, h = 24;
    const gpu::SkyFrameParams frame = frameFor(c.sunElevation, c.sunAzimuth, c.cameraY, w, h);
    auto target = vk::Image::create(gpu(), {uint32_t(w), uint32_t(h), 1}, Atmosphere::kFormat,
                                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT);
    ASSERT_TRUE(target.ok());
    atm_->setFrame(frame);
    ASSERT_TRUE(gpu().submitAndWait([&](VkCommandBuffer cmd) {
                       atm_->recordSkyView(cmd, nullptr);
                       atm_->recordAerial(cmd, nullptr);
                       atm_->recordSky(cmd, *target, nullptr);
                     }).ok());

    const ref::Table skyView = ref::computeSkyView(params_, reference_, frame, reducedSizes().skyView);
    const ref::Table gpuSkyView = readTable(atm_->skyView());
    Deviation d = compareTables(gpuSkyView, skyView, false);
    EXPECT_LT(d.worst, kScatteringTolerance) << "sky view at " << d.x << "," << d.y;

    const ref::AerialTables aerial = ref::computeAerial(params_, reference_, frame, reducedSizes().aerial);
    d = compareTables(readTable(atm_->aerialInscatter()), aerial.inscatter, false);
    EXPECT_LT(d.worst, kScatteringTolerance) << "aerial in-scatter at " << d.x << "," << d.y << "," << d.z;
    d = compareTables(readTable(atm_->aerialTransmittance()), aerial.transmittance, true);
    EXPECT_LT(d.worst, kTransmittanceTolerance) << "aerial transmittance at " << d.x << "," << d.y << "," << d.z;

    // The sky pass per pixel, evaluated on the GPU's own tables so only the pass itself is compared.
    ref::PrecomputedTables gpuTables{readTable(atm_->transmittance()), readTable(atm_->multiscatter()),
                                     readTable(atm_->irradiance())};
    const ref::Table image = readTable(*target);
    double worst = 0.0;
    // Every pixel, those the horizon crosses too: anti-aliased, they blend the ground and the sky
    // by a share that float and double compute alike (where the pixel centre's side alone
    // decided, a ray grazing the horizon could hit the ground in float and miss it in double).
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const glm::dvec3 expected = ref::skyPixel(params_, gpuTables, gpuSkyView, frame, x + 0.5, y + 0.5);
        for (int ch = 0; ch < 3; ++ch)
          worst = std::max(worst, std::abs(image.at(x, y)[ch] - expected[ch]) / std::max(expected[ch], 1e-6));
      }
    EXPECT_LT(worst, kScatteringTolerance);
  }
}

TEST_F(AtmosphereGpu, PreparingTheSameParametersAgainDoesNothing) {
  auto rep = atm_->prepare(params_, nullptr);
  ASSERT_TRUE(rep.ok());
  EXPECT_FALSE(rep->computed);
  EXPECT_FALSE(rep->loadedFromCache);
}

class AtmosphereCache : public test::GpuTest {
 protected:
  void SetUp() override {
    GpuTest::SetUp();
    dir_ = std::filesystem::temp_directory_path() / ("cumulus-atm-cache-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override {
    std::filesystem::remove_all(dir_);
    GpuTest::TearDown();
  }
  std::filesystem::path dir_;
};

TEST_F(AtmosphereCache, WarmStartLoadsIdenticalTablesAndCorruptionRecomputes) {
  const BlobCache cache(dir_);
  const gpu::AtmosphereParams params = toGpu(AtmosphereSettings{});
  auto first = Atmosphere::create(gpu(), reducedSizes());
  ASSERT_TRUE(first.ok());
  auto cold = (*first)->prepare(params, &cache);
  ASSERT_TRUE(cold.ok());
  EXPECT_TRUE(cold->computed);
  const auto file = cache.pathFor("atmosphere", precomputedKey(params, reducedSizes()));
  ASSERT_TRUE(std::filesystem::exists(file));

  auto second = Atmosphere::create(gpu(), reducedSizes());
  ASSERT_TRUE(second.ok());
  auto warm = (*second)->prepare(params, &cache);
  ASSERT_TRUE(warm.ok());
  EXPECT_FALSE(warm->computed);
  EXPECT_TRUE(warm->loadedFromCache);
  for (auto img : {&Atmosphere::transmittance, &Atmosphere::multiscatter, &Atmosphere::irradiance}) {
    auto a = ((**first).*img)().readback(gpu());
    auto b = ((**second).*img)().readback(gpu());
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(*a, *b);
  }

  // Flip a byte in the payload: the file fails its checksum and the tables are recomputed.
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    char c = 0x55;
    f.write(&c, 1);
  }
  auto third = Atmosphere::create(gpu(), reducedSizes());
  ASSERT_TRUE(third.ok());
  auto again = (*third)->prepare(params, &cache);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->computed);
  EXPECT_NE(again->cacheWarning.find("checksum"), std::string::npos) << again->cacheWarning;
  // ...and stored again, so the next start is warm.
  auto fourth = Atmosphere::create(gpu(), reducedSizes());
  ASSERT_TRUE(fourth.ok());
  auto warmAgain = (*fourth)->prepare(params, &cache);
  ASSERT_TRUE(warmAgain.ok());
  EXPECT_TRUE(warmAgain->loadedFromCache);

  // A changed parameter is a different key: computed, not loaded.
  AtmosphereSettings hazy;
  hazy.mieDensityScale = 3.0;
  auto changed = (*fourth)->prepare(toGpu(hazy), &cache);
  ASSERT_TRUE(changed.ok());
  EXPECT_TRUE(changed->computed);
}

}  // namespace
}  // namespace cumulus::atmosphere
