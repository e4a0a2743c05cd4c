// The cloud particle pass on the GPU: volume-aware blending of two intersecting homogeneous
// ellipsoids against a brute-force ray march, pixel by pixel; plain alpha blending, on the same
// scene, visibly is not a merge.
#include <gtest/gtest.h>

#include <cstring>
#include <optional>
#include <glm/gtc/packing.hpp>

#include "atmosphere/atmosphere.hpp"
#include "atmosphere/settings.hpp"
#include "clouds/cloud_pass.hpp"
#include "common/geometry.hpp"
#include "core/renderer.hpp"
#include "emission_march.hpp"
#include "clouds/volume_blend_lib.hpp"
#include "gpu_fixture.hpp"
#include "lut_fixture.hpp"
#include "lut/noise.hpp"
#include "lut/particle_lib.hpp"
#include "shared/prelude.h"

namespace cumulus::clouds {
namespace cullref {
CUMULUS_SHADER_TYPES(float)
#include "lib/cull.glsl"
}  // namespace cullref
namespace {

using test::gpu;

// The GPU result passes through the RGBA16F cloud target, rounded toward zero on lavapipe: up
// to one half-float ulp, 2^-10 relative. Single-precision geometry adds kAbsTolerance (in units
// of the source) at most; it needs the well-conditioned discriminant of shading.glsl (the
// textbook b^2 - ac was 3 ulp off at the silhouettes and failed this test).
constexpr double kHalfTolerance = 1.0 / 1024.0;
constexpr double kAbsTolerance = 2e-4;
constexpr int kMarchSteps = 4000;
constexpr double kContactMargin_m = 0.5;  // error O(step^2) per boundary: < 1e-6 here

struct Ellipsoid {
  glm::dvec3 centre_m;  // camera-relative
  glm::dmat3 axes;      // columns: unit axes
  glm::dvec3 radii_m;
  double sigma, source;
};

lut::gpu::CloudParticle toGpu(const Ellipsoid& e) {
  lut::gpu::CloudParticle p{};
  p.centre_m = glm::vec4(glm::vec3(e.centre_m), float(e.sigma));
  p.axisX = glm::vec4(glm::vec3(e.axes[0]), float(e.radii_m.x));
  p.axisY = glm::vec4(glm::vec3(e.axes[1]), float(e.radii_m.y));
  p.axisZ = glm::vec4(glm::vec3(e.axes[2]), float(e.radii_m.z));
  p.extra = glm::vec4(0.0f, -2.0f, 0.0f, float(e.source));  // cut below the ellipsoid: none; nothing towards the sun
  return p;
}

std::optional<test::Segment> chord(const Ellipsoid& e, glm::dvec3 dir) {
  glm::dvec3 q(0.0), dq(0.0);
  for (int i = 0; i < 3; ++i) {
    q[i] = glm::dot(-e.centre_m, e.axes[i]) / e.radii_m[i];
    dq[i] = glm::dot(dir, e.axes[i]) / e.radii_m[i];
  }
  const double a = glm::dot(dq, dq), b = glm::dot(q, dq), c = glm::dot(q, q) - 1.0;
  const double disc = b * b - a * c;
  if (disc <= 0.0) return std::nullopt;
  const double t0 = std::max(0.0, (-b - std::sqrt(disc)) / a), t1 = (-b + std::sqrt(disc)) / a;
  if (t1 <= t0) return std::nullopt;
  return test::Segment{t0, t1, e.sigma, e.source};
}

class CloudsGpu : public test::GpuTest {
 protected:
  static void SetUpTestSuite() {
    auto atm = atmosphere::Atmosphere::create(gpu());
    ASSERT_TRUE(atm.ok()) << atm.error().message;
    atm_ = std::move(atm).value().release();
    auto rep = atm_->prepare(atmosphere::toGpu(atmosphere::AtmosphereSettings{}), nullptr);
    ASSERT_TRUE(rep.ok()) << rep.error().message;
    auto tex = lut::CloudLutTextures::create(gpu(), test::smallCloudTables());
    ASSERT_TRUE(tex.ok()) << tex.error().message;
    luts_ = new lut::CloudLutTextures(std::move(tex).value());
    auto pass = CloudPass::create(gpu());
    ASSERT_TRUE(pass.ok()) << pass.error().message;
    pass_ = std::move(pass).value().release();
    auto compute = CloudPass::create(gpu(), BlendPath::Compute);
    ASSERT_TRUE(compute.ok()) << compute.error().message;
    computePass_ = std::move(compute).value().release();
  }
  static void TearDownTestSuite() {
    delete computePass_;
    delete pass_;
    delete luts_;
    delete atm_;
  }

  // Renders the particles (back to front) with a camera looking north from 2 m; returns the
  // cloud target's premultiplied (radiance, opacity) per pixel.
  std::vector<glm::vec4> render(const std::vector<Ellipsoid>& ellipsoids, Blending blending, int downscale = 1,
                                CloudPass* pass = nullptr) {
    if (!pass) pass = pass_;
    std::vector<lut::gpu::CloudParticle> particles;
    for (const auto& e : ellipsoids) particles.push_back(toGpu(e));
    lut::gpu::CloudFrameParams cf{};
    const glm::mat4 m = Renderer::clipFromView(request_);
    cf.clipFromView0 = m[0];
    cf.clipFromView1 = m[1];
    cf.clipFromView2 = m[2];
    cf.clipFromView3 = m[3];
    cf.toSun = glm::vec4(0.0f, 1.0f, 0.0f, 0.9f);
    cf.lut = glm::vec4(float(luts_->minOpticalRadius()), 1.0f, 1.0f, 0.0f);  // z = 1: the test medium
    cf.scatSize = glm::vec4(luts_->scatteringSize());
    cf.odSize = glm::vec4(luts_->opticalDepthSize());
    const vk::Extent3 size{uint32_t(request_.output.width), uint32_t(request_.output.height), 1};
    EXPECT_TRUE(pass->upload(particles, cf, size, downscale, blending).ok());
    if (!sky_.get()) {
      sky_ = std::move(vk::Image::create(gpu(), size, atmosphere::Atmosphere::kFormat,
                                         VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT)).value();
      out_ = std::move(vk::Image::create(gpu(), size, atmosphere::Atmosphere::kFormat, VK_IMAGE_USAGE_STORAGE_BIT)).value();
    }
    atm_->setFrame(Renderer::frameParams(request_));
    Status recorded;
    EXPECT_TRUE(gpu().submitAndWait([&](VkCommandBuffer cmd) {
      atm_->recordSkyView(cmd, nullptr);
      atm_->recordAerial(cmd, nullptr);
      atm_->recordSky(cmd, sky_, nullptr);
      recorded = pass->record(cmd, *luts_, *atm_, out_, nullptr);
    }).ok());
    EXPECT_TRUE(recorded.ok()) << recorded.error().message;
    auto bytes = pass->clouds().readback(gpu());
    EXPECT_TRUE(bytes.ok());
    std::vector<glm::vec4> px(size.width * size.height);
    const auto* h = reinterpret_cast<const uint16_t*>(bytes->data());
    for (size_t i = 0; i < px.size(); ++i)
      for (int c = 0; c < 4; ++c) px[i][c] = glm::unpackHalf1x16(h[4 * i + c]);
    return px;
  }

  static std::vector<glm::vec4> readFloat(const vk::Image& image) {
    auto bytes = image.readback(gpu());
    EXPECT_TRUE(bytes.ok());
    std::vector<glm::vec4> px(bytes->size() / sizeof(glm::vec4));
    std::memcpy(px.data(), bytes->data(), px.size() * sizeof(glm::vec4));
    return px;
  }

  // The view direction of pixel (x, y)'s centre, from the same matrix the GPU uses.
  glm::dvec3 rayOf(int x, int y) const {
    const glm::dmat4 inv = glm::inverse(glm::dmat4(Renderer::clipFromView(request_)));
    const glm::dvec2 ndc((x + 0.5) / request_.output.width * 2.0 - 1.0, (y + 0.5) / request_.output.height * 2.0 - 1.0);
    const glm::dvec4 p = inv * glm::dvec4(ndc, 0.5, 1.0);
    return glm::normalize(glm::dvec3(p) / p.w);
  }

  static RenderRequest makeRequest() {
    RenderRequest r;
    r.camera.position_m = {0.0, 2.0, 0.0};
    r.camera.heading_deg = 0.0;
    r.camera.pitch_deg = 0.0;
    r.camera.vfov_deg = 30.0;
    r.output.width = 96;
    r.output.height = 72;
    return r;
  }

  RenderRequest request_ = makeRequest();
  vk::Image sky_, out_;
  static atmosphere::Atmosphere* atm_;
  static lut::CloudLutTextures* luts_;
  static CloudPass* pass_;         // the device's preferred path (raster order on lavapipe)
  static CloudPass* computePass_;  // the portable path
};
atmosphere::Atmosphere* CloudsGpu::atm_ = nullptr;
lut::CloudLutTextures* CloudsGpu::luts_ = nullptr;
CloudPass* CloudsGpu::pass_ = nullptr;
CloudPass* CloudsGpu::computePass_ = nullptr;

TEST_F(CloudsGpu, VolumeAwareBlendingOfTwoEllipsoidsMatchesARayMarch) {
  for (CloudPass* pass : {pass_, computePass_}) {
    SCOPED_TRACE(toString(pass->path()));
    const CameraBasis basis = cameraBasis(0.0, 0.0, 0.0);
    const glm::dvec3 forward = basis.forward, right = basis.right, up = basis.up;
    // Two intersecting ellipsoids ~10 m ahead, the second turned, denser and three times as bright.
    const double c = std::cos(0.6), s = std::sin(0.6);
    const glm::dmat3 turned(glm::dvec3(c, 0.0, s), glm::dvec3(0.0, 1.0, 0.0), glm::dvec3(-s, 0.0, c));
    const Ellipsoid far{forward * 10.5 + right * 0.5 + up * 0.2, turned, {1.2, 1.0, 0.9}, 1.5, 3.0};
    const Ellipsoid near{forward * 10.0 - right * 0.5, glm::dmat3(right, up, glm::cross(right, up)), {1.5, 0.9, 1.0}, 0.8, 1.0};
    const auto volume = render({far, near}, Blending::Volume, 1, pass);
    const auto alpha = render({far, near}, Blending::Alpha, 1, pass);
    double worst = 0.0, worstAlpha = 0.0;
    int both = 0, failures = 0;
    for (int y = 0; y < request_.output.height; ++y)
      for (int x = 0; x < request_.output.width; ++x) {
        const glm::dvec3 dir = rayOf(x, y);
        std::vector<test::Segment> segs;
        for (const auto* e : {&far, &near})
          if (auto sgm = chord(*e, dir)) segs.push_back(*sgm);
        const auto ref = test::marchEmissionAbsorption(segs, kMarchSteps);
        const glm::vec4 got = volume[size_t(y * request_.output.width + x)];
        const double err = std::abs(got.x - ref.radiance);
        const double errAlpha = std::abs(got.w - (1.0 - ref.transmittance));
        worst = std::max(worst, err);
        if (segs.size() == 2) {
          ++both;
          worstAlpha = std::max(worstAlpha, std::abs(alpha[size_t(y * request_.output.width + x)].x - ref.radiance));
        }
        const double bound = kHalfTolerance * ref.radiance + kAbsTolerance;
        if ((err > bound || errAlpha > kHalfTolerance + kAbsTolerance) && ++failures <= 5)
          ADD_FAILURE() << "pixel (" << x << ", " << y << "): GPU " << got.x << " / " << got.w << ", march " << ref.radiance
                        << " / " << 1.0 - ref.transmittance << " (" << segs.size() << " particles)";
      }
    EXPECT_EQ(failures, 0);
    EXPECT_GT(both, 300) << "the ellipsoids must overlap on screen";
    EXPECT_GT(worstAlpha, 20.0 * (kHalfTolerance * 3.0 + kAbsTolerance)) << "alpha blending must differ where they overlap";
    std::printf("%s: worst radiance error %.2e volume-aware, %.2e alpha (%d pixels see both)\n", toString(pass->path()), worst,
                worstAlpha, both);
  }
}

// Three overlapping ellipsoids: a pixel's open layer is merged twice, so it carries a front part
// (lib/volume_blend.glsl's split_m and tauFront, through the raster path's attachments and the
// compute path's registers). Both paths against the same blend run on the CPU in double, with
// the chords the test medium gives (no march: three particles are not merged exactly). With the
// raster path's front part dropped on its way through the attachments, its worst error was 0.345.
TEST_F(CloudsGpu, ThreeOverlappingEllipsoidsBlendAsOnTheCpu) {
  for (CloudPass* pass : {pass_, computePass_}) {
    SCOPED_TRACE(toString(pass->path()));
    const CameraBasis basis = cameraBasis(0.0, 0.0, 0.0);
    const glm::dvec3 forward = basis.forward, right = basis.right, up = basis.up;
    const glm::dmat3 aligned(right, up, glm::cross(right, up));
    // Back to front: a dense bright one behind, a thin one around it, a dark one in front.
    const std::vector<Ellipsoid> e = {{forward * 12.0 + right * 0.4, aligned, {1.0, 1.1, 1.6}, 1.2, 3.0},
                                      {forward * 11.0 - up * 0.2, aligned, {1.6, 0.9, 2.4}, 0.3, 1.0},
                                      {forward * 9.8 - right * 0.3 + up * 0.3, aligned, {1.1, 0.8, 1.2}, 0.6, 0.4}};
    const auto got = render(e, Blending::Volume, 1, pass);
    double worst = 0.0;
    int three = 0, failures = 0;
    for (int y = 0; y < request_.output.height; ++y)
      for (int x = 0; x < request_.output.width; ++x) {
        const glm::dvec3 dir = rayOf(x, y);
        clouds::ref::VolumeBlendState st = clouds::ref::vbEmpty();
        int hits = 0;
        for (const auto& el : e)
          if (auto sg = chord(el, dir)) {
            const double tau = sg->sigma * (sg->back_m - sg->front_m);
            st = clouds::ref::vbAdd(st, clouds::ref::vbLayer(sg->front_m, sg->back_m, tau, glm::dvec3(sg->source * clouds::ref::vbOpacity(tau))));
            ++hits;
          }
        const glm::dvec4 want = clouds::ref::vbResolve(st);
        const glm::vec4 g = got[size_t(y * request_.output.width + x)];
        const double err = std::abs(g.x - want.x);
        worst = std::max(worst, err);
        three += hits == 3;
        // The half-float target, and each of the three chords' float geometry (kAbsTolerance).
        if (err > kHalfTolerance * want.x + 3.0 * kAbsTolerance && ++failures <= 5)
          ADD_FAILURE() << "pixel (" << x << ", " << y << "): GPU " << g.x << ", CPU " << want.x << " (" << hits << " particles)";
      }
    EXPECT_EQ(failures, 0);
    EXPECT_GT(three, 200) << "the three ellipsoids must overlap on screen";
    std::printf("%s: three ellipsoids, worst radiance error against the CPU's blend %.2e (%d pixels see all three)\n",
                toString(pass->path()), worst, three);
  }
}

TEST_F(CloudsGpu, CameraInsideOrNearAParticle) {
  // The proxy the rasterizer draws changes with the camera's distance (lib/particle.glsl): a
  // rectangle over the whole view from inside or near a particle, the silhouette polygon from
  // further away. Each case matches the ray march pixel by pixel, volume-aware in front of a
  // second particle and alone with plain alpha blending (its own pipeline, the same proxy); a
  // proxy that misses pixels or is culled away loses the particle there. The compute path,
  // which bins exact screen rectangles and draws no proxy, runs the same cases as a control.
  // The camera is 50 m up, so the ground cuts nothing.
  request_.camera.position_m = {0.0, 50.0, 0.0};
  const CameraBasis basis = cameraBasis(0.0, 0.0, 0.0);
  const glm::dvec3 forward = basis.forward, right = basis.right, up = basis.up;
  const glm::dmat3 axes(right, up, glm::cross(right, up));
  const Ellipsoid behind{forward * 14.0 + right * 1.0, axes, {3.0, 2.0, 2.5}, 0.6, 2.0};
  struct Case {
    const char* name;
    Ellipsoid e;
    double minDistance, maxDistance;  // of the camera from the centre, in the unit-sphere frame
  };
  // Radii (3, 2.5, 4) along (right, up, back): the second case puts the camera at (0.7, 0.7, 0.7)
  // in the particle's unit frame, inside its box but 1.21 radii out.
  const Case cases[] = {
      {"camera inside", {forward * 1.0, axes, {3.0, 2.5, 4.0}, 0.3, 1.0}, 0.0, 1.0},
      {"inside the box, outside the ellipsoid", {forward * 2.8 - right * 2.1 - up * 1.75, axes, {3.0, 2.5, 4.0}, 0.4, 1.0}, 1.0,
       lut::ref::PROXY_MIN_DISTANCE},
      {"just beyond the near threshold", {forward * 5.4 + right * 0.5, axes, {3.0, 2.5, 4.0}, 0.4, 1.0},
       lut::ref::PROXY_MIN_DISTANCE, 1.5},
  };
  for (const Case& c : cases) {
    glm::dvec3 e;
    for (int i = 0; i < 3; ++i) e[i] = glm::dot(-c.e.centre_m, c.e.axes[i]) / c.e.radii_m[i];
    ASSERT_GT(glm::length(e), c.minDistance) << c.name;
    ASSERT_LT(glm::length(e), c.maxDistance) << c.name;
  }
  for (CloudPass* pass : {pass_, computePass_})
    for (const Case& c : cases)
      for (Blending blending : {Blending::Volume, Blending::Alpha}) {
        SCOPED_TRACE(std::string(toString(pass->path())) + ", " + c.name + (blending == Blending::Alpha ? ", alpha" : ""));
        // Alpha blending of one particle is exact; of two overlapping ones it is not.
        std::vector<Ellipsoid> scene = {c.e};
        if (blending == Blending::Volume) scene.insert(scene.begin(), behind);
        const auto got = render(scene, blending, 1, pass);
        int failures = 0, covered = 0;
        for (int y = 0; y < request_.output.height; ++y)
          for (int x = 0; x < request_.output.width; ++x) {
            const glm::dvec3 dir = rayOf(x, y);
            std::vector<test::Segment> segs;
            for (const auto& e : scene)
              if (auto sgm = chord(e, dir)) segs.push_back(*sgm);
            covered += chord(c.e, dir) ? 1 : 0;
            const auto ref = test::marchEmissionAbsorption(segs, kMarchSteps);
            const glm::vec4 px = got[size_t(y * request_.output.width + x)];
            if (std::abs(px.x - ref.radiance) > kHalfTolerance * ref.radiance + kAbsTolerance && ++failures <= 3)
              ADD_FAILURE() << "pixel (" << x << ", " << y << "): GPU " << px.x << ", march " << ref.radiance;
          }
        EXPECT_EQ(failures, 0);
        EXPECT_GT(covered, request_.output.width * request_.output.height / 10) << "the particle must fill part of the view";
      }
}

TEST_F(CloudsGpu, TheSunGridImageGrowsWithTheParticles) {
  // Each particle's grid of sun depth readings is a square of the grid image, 256 squares to a
  // row (lib/sun_depth.glsl, sunGridImageSize): a pass that drew fewer particles before must grow
  // the image when more come, or light.comp's stores and the shading's loads for the particles
  // beyond it would fall outside the image. It never shrinks (fewer particles fit).
  const Ellipsoid small{glm::dvec3(0.0, 2.0, 400.0), glm::dmat3(1.0), {2.0, 2.0, 2.0}, 0.1, 1.0};
  for (CloudPass* pass : {pass_, computePass_}) {
    SCOPED_TRACE(toString(pass->path()));
    for (auto [count, rows] : {std::pair{1, 1}, std::pair{CLOUD_SUN_GRID_TILES_PER_ROW + 44, 2}, std::pair{2, 2}}) {
      render(std::vector<Ellipsoid>(size_t(count), small), Blending::Volume, 1, pass);
      EXPECT_EQ(pass->sunGrid().extent().width, uint32_t(CLOUD_SUN_GRID_TILES_PER_ROW * CLOUD_SUN_GRID)) << count << " particles";
      EXPECT_GE(pass->sunGrid().extent().height, uint32_t(rows * CLOUD_SUN_GRID)) << count << " particles";
    }
    EXPECT_EQ(pass->sunGrid().extent().height, uint32_t(2 * CLOUD_SUN_GRID)) << "the image grew more than needed";
  }
}

TEST_F(CloudsGpu, MoreParticlesThanTheSunGridImageHoldsIsAClearError) {
  // One more particle than a grid image of the device's largest height holds: refused before
  // anything is allocated, with both numbers in the message.
  const uint32_t limit = gpu().properties().limits.maxImageDimension2D;
  const size_t count = size_t(limit / CLOUD_SUN_GRID) * CLOUD_SUN_GRID_TILES_PER_ROW + 1;
  const std::vector<lut::gpu::CloudParticle> particles(count);
  lut::gpu::CloudFrameParams cf{};
  const auto st = pass_->upload(particles, cf, {96, 72, 1}, 1, Blending::Volume);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().kind, ErrorKind::InvalidArgument);
  EXPECT_NE(st.error().message.find(std::to_string(count) + " cloud particles need a sun grid image"), std::string::npos)
      << st.error().message;
  EXPECT_NE(st.error().message.find(std::to_string(limit)), std::string::npos) << st.error().message;
}

TEST_F(CloudsGpu, OrderedCompactionKeepsThoseInViewInOrder) {
  // Particles all around the camera: the device's compaction must list exactly those the shared
  // frustum test keeps (lib/cull.glsl, here compiled in float like the GPU), in their order.
  lut::Pcg32 rng(9);
  std::vector<Ellipsoid> es;
  for (int i = 0; i < 700; ++i) {  // more than two cull chunks
    const glm::dvec3 c(rng.uniform() * 200.0 - 100.0, rng.uniform() * 60.0 - 30.0, rng.uniform() * 200.0 - 100.0);
    es.push_back({c, glm::dmat3(1.0), glm::dvec3(1.0 + 3.0 * rng.uniform()), 1.0, 1.0});
  }
  render(es, Blending::Volume);
  auto got = pass_->visibleParticles();
  ASSERT_TRUE(got.ok()) << got.error().message;
  const glm::mat4 m = Renderer::clipFromView(request_);
  std::vector<uint32_t> expected;
  for (uint32_t i = 0; i < es.size(); ++i) {
    const auto p = toGpu(es[i]);
    if (cullref::sphereInFrustum(m[0], m[1], m[2], m[3], glm::vec3(p.centre_m), std::max({p.axisX.w, p.axisY.w, p.axisZ.w})))
      expected.push_back(i);
  }
  EXPECT_EQ(*got, expected);
  EXPECT_GT(expected.size(), 20u);
  EXPECT_LT(expected.size(), es.size() / 2) << "most of them are out of view";
}

TEST_F(CloudsGpu, ReducedResolutionKeepsTheGroundInFrontOfClouds) {
  // An ellipsoid half below the ground, 12 m ahead of a camera 2 m up, drawn at full and 1/4
  // resolution. Where the ground is nearer than the ellipsoid the output is exactly the sky (the
  // fragment cut and the depth-aware upsample both hold); above the cut the cloud is there. At
  // 1/4 resolution a low-resolution texel's depth is that of its own ray, so within a texel of
  // the contact line the test compares with another ray's depth: kContactMargin_m spares those
  // pixels (measured: none fails beyond 0.3 m here; without the depth test 86 pixels fail).
  const CameraBasis basis = cameraBasis(0.0, 0.0, 0.0);
  request_.camera.pitch_deg = -5.0;
  const Ellipsoid e{basis.forward * 12.0 - glm::dvec3(0.0, 2.0, 0.0), glm::dmat3(1.0), {2.0, 1.5, 2.0}, 2.0, 1.0};
  for (CloudPass* pass : {pass_, computePass_}) {
    for (int downscale : {1, 4}) {
      SCOPED_TRACE(toString(pass->path()));
      render({e}, Blending::Volume, downscale, pass);
      const auto out = readFloat(out_), sky = readFloat(sky_);
      int hidden = 0, cloudy = 0, missing = 0;
      for (int y = 0; y < request_.output.height; ++y)
        for (int x = 0; x < request_.output.width; ++x) {
          const glm::dvec3 dir = rayOf(x, y);
          const auto c = chord(e, dir);
          if (!c) continue;
          // The ground plane is 2 m below (the planet's curvature is nothing over 20 m).
          const double ground = dir.y < 0.0 ? 2.0 / -dir.y : 1e30;
          const size_t i = size_t(y * request_.output.width + x);
          if (ground < c->front_m - (downscale == 1 ? 0.0 : kContactMargin_m)) {
            ++hidden;
            EXPECT_EQ(out[i], sky[i]) << "pixel (" << x << ", " << y << ") shows a cloud behind the ground, downscale " << downscale;
          } else if (ground > c->front_m + 0.5 && c->back_m - c->front_m > 0.5) {
            ++cloudy;
            if (glm::length(glm::vec3(out[i]) - glm::vec3(sky[i])) < 0.05f) ++missing;
          }
        }
      EXPECT_GT(hidden, 200) << downscale;
      EXPECT_GT(cloudy, 200) << downscale;
      EXPECT_LT(missing, cloudy / 50) << "the cloud above the ground must show, downscale " << downscale;
    }
  }
}

}  // namespace
}  // namespace cumulus::clouds
