// Render tests against a running cumulus-server, normally the container image: .ci/container
// starts it and sets CUMULUS_CONTAINER_URL (http://127.0.0.1:PORT); without it every test skips,
// so a plain ctest run skips them. Each case POSTs a request to /v1/render, decodes the EXR and
// compares it with a golden made by the host build (tests/golden/container_*.exr), by the metric
// and tolerance of golden_test.cpp: the point is that the containerised service gives the image
// the host build gives.
// CUMULUS_UPDATE_GOLDENS=1 renders the same requests in-process on the host and rewrites the
// goldens (no server needed; with CUMULUS_CONTAINER_URL also set, the server is then compared).
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "core/renderer.hpp"
#include "core/request.hpp"
#include "golden_compare.hpp"
#include "core/version.hpp"
#include "image/exr.hpp"
#include "image/metrics.hpp"

namespace fs = std::filesystem;
using namespace cumulus;

namespace {

struct Case {
  const char* golden;  // tests/golden/<golden>.exr
  const char* body;    // the request, as a client sends it
  int width, height;
  image::ExrEnvmap envmap;
};

const Case kFrame{"container_frame",
                  R"({"camera":{"heading_deg":20,"pitch_deg":12},"sun":{"elevation_deg":35,"azimuth_deg":40},)"
                  R"("clouds":{"coverage":0.5},"output":{"width":320,"height":180,"format":"exr"}})",
                  320, 180, image::ExrEnvmap::None};
const Case kCubeMap{"container_cubemap", R"({"camera":{"kind":"cubemap"},"output":{"width":64,"format":"exr"}})",
                    64, 384, image::ExrEnvmap::Cube};
const Case kPanorama{"container_panorama", R"({"camera":{"kind":"equirect"},"output":{"width":256,"format":"exr"}})",
                     256, 128, image::ExrEnvmap::LatLong};

std::string baseUrl() {
  const char* url = std::getenv("CUMULUS_CONTAINER_URL");
  return url ? std::string(url) : std::string();
}

bool updating() {
  const char* update = std::getenv("CUMULUS_UPDATE_GOLDENS");
  return update && std::string(update) == "1";
}

std::vector<uint8_t> bytesOf(const std::string& s) { return {s.begin(), s.end()}; }

httplib::Client client() {
  httplib::Client c(baseUrl());
  c.set_connection_timeout(10, 0);
  c.set_read_timeout(120, 0);
  return c;
}

RenderRequest parsed(const Case& c) {
  ParseOutcome p = parseRequest(c.body);
  EXPECT_TRUE(p.ok()) << c.golden << ": " << p.describe();
  return p.request;
}

// The host's render of a case: the golden's source. The reference-particle tables come from the
// test LUT cache in the build tree (ctest's cumulus_fill_test_lut_cache fills it), else ~40 s.
image::FloatImage renderOnHost(const Case& c) {
  static std::unique_ptr<Renderer> renderer = [] {
    RendererOptions o;
    o.cacheDir = (fs::path(CUMULUS_TEST_OUT_DIR) / "lut-cache").string();
    auto made = Renderer::create(o);
    if (!made) {
      ADD_FAILURE() << "cannot create the renderer: " << made.error().message;
      return std::unique_ptr<Renderer>();
    }
    return std::move(made).value();
  }();
  if (!renderer) return {};
  auto out = renderer->render(parsed(c));
  EXPECT_TRUE(out.ok()) << (out.ok() ? "" : out.error().message);
  return out.ok() ? out->image : image::FloatImage();
}

class Container : public ::testing::Test {
 protected:
  void SetUp() override {
    if (baseUrl().empty() && !updating())
      GTEST_SKIP() << "CUMULUS_CONTAINER_URL is not set (.ci/container sets it to the running container)";
  }
};

void checkCase(const Case& c) {
  const fs::path golden = fs::path(CUMULUS_GOLDEN_DIR) / (std::string(c.golden) + ".exr");
  if (updating()) {
    const image::FloatImage host = renderOnHost(c);
    ASSERT_FALSE(host.empty());
    ASSERT_TRUE(image::writeExr(golden, host, image::ExrPixelType::Float, {{"cumulus:golden", c.golden}}).ok());
    std::printf("updated golden %s (rendered on the host)\n", golden.string().c_str());
    if (baseUrl().empty()) return;
  }

  auto cli = client();
  const auto start = std::chrono::steady_clock::now();
  auto res = cli.Post("/v1/render", c.body, "application/json");
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(res) << "no answer from " << baseUrl() << ": " << httplib::to_string(res.error());
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/x-exr");
  EXPECT_EQ(res->get_header_value("X-Cumulus-Version"), kRendererName) << "the container runs another renderer version";

  image::Attributes attrs;
  image::ExrEnvmap envmap = image::ExrEnvmap::None;
  auto img = image::decodeExr(bytesOf(res->body), &attrs, &envmap);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, c.width);
  EXPECT_EQ(img->height, c.height);
  EXPECT_EQ(envmap, c.envmap) << "the EXR's envmap attribute";
  // The service canonicalised the request exactly as the host's parser does.
  EXPECT_EQ(attrs["cumulus:request"], outputAttributes(parsed(c))["cumulus:request"]);

  auto expected = image::readExr(golden);
  ASSERT_TRUE(expected.ok()) << "missing golden " << golden << " (run with CUMULUS_UPDATE_GOLDENS=1 to create it): "
                             << expected.error().message;
  std::printf("%s: %dx%d in %.0f ms (X-Render-Time-Ms %s), against the host's golden:\n", c.golden, img->width,
              img->height, ms, res->get_header_value("X-Render-Time-Ms").c_str());
  test::expectMatchesGolden(c.golden, *img, *expected);
}

TEST_F(Container, IsAliveAndReady) {
  if (baseUrl().empty()) GTEST_SKIP() << "updating goldens only";
  auto cli = client();
  auto health = cli.Get("/healthz");
  ASSERT_TRUE(health) << "no answer from " << baseUrl() << ": " << httplib::to_string(health.error());
  EXPECT_EQ(health->status, 200);
  EXPECT_NE(health->body.find(kRendererName), std::string::npos) << health->body;
  auto ready = cli.Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 200) << ready->body;
}

TEST_F(Container, PerspectiveFrameWithCloudsMatchesHostGolden) { checkCase(kFrame); }
TEST_F(Container, CubeMapMatchesHostGolden) { checkCase(kCubeMap); }
TEST_F(Container, PanoramaMatchesHostGolden) { checkCase(kPanorama); }

}  // namespace
