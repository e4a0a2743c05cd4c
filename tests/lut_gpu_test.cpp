// Reference-particle LUTs on the GPU: the packed 4D lookups against the CPU's 4D
// interpolation, and the single-particle render against the CPU evaluation of the same path.
#include <gtest/gtest.h>

#include <cstring>
#include <span>
#include <string_view>
#include <glm/gtc/packing.hpp>

#include "gpu_fixture.hpp"
#include "lut_fixture.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "lut/noise.hpp"
#include "lut/particle_lib.hpp"
#include "clouds/silhouette_lib.hpp"

namespace cumulus::lut {
namespace {

using test::gpu;
using LutGpu = test::GpuTest;

CloudLutTables smallTables() { return test::smallCloudTables(); }

// The GPU holds half floats: the CPU interpolates the same rounded values.
CloudLutTables roundedToHalf(CloudLutTables t) {
  auto h = [](float v) { return glm::unpackHalf1x16(glm::packHalf1x16(v)); };
  for (auto& v : t.opticalDepth.texels) v = {h(v.x), h(v.y)};
  for (auto& v : t.scattering.single) v = h(v);
  for (auto& v : t.scattering.multiple) v = h(v);
  return t;
}

// Runs a test compute shader with one invocation per query (64 per group) and reads back its
// vec4 results from `results`.
std::vector<glm::vec4> runQueries(std::string_view shader, std::span<const vk::BindingDecl> decls,
                                  std::span<const vk::Bind> binds, const vk::Buffer& results, size_t count) {
  auto prog = vk::Program::compute(gpu(), shader, decls, 0);
  EXPECT_TRUE(prog.ok()) << prog.error().message;
  auto arena = vk::DescriptorArena::create(gpu(), 1);
  EXPECT_TRUE(arena.ok());
  if (!prog.ok() || !arena.ok()) return {};
  auto set = arena->set(gpu(), *prog, binds);
  EXPECT_TRUE(set.ok());
  if (!set.ok()) return {};
  EXPECT_TRUE(gpu().submitAndWait([&](VkCommandBuffer cmd) {
                     vk::dispatch(cmd, *prog, *set, nullptr, 0, {uint32_t(count), 1, 1}, {64, 1, 1});
                   }).ok());
  auto out = results.readback(gpu());
  EXPECT_TRUE(out.ok());
  std::vector<glm::vec4> r(count);
  if (out.ok() && out->size() >= count * sizeof(glm::vec4)) std::memcpy(r.data(), out->data(), count * sizeof(glm::vec4));
  return r;
}

TEST_F(LutGpu, PackedLookupsEqualTheCpuInterpolation) {
  const CloudLutTables tables = smallTables();
  const CloudLutTables cpu = roundedToHalf(tables);
  auto tex = CloudLutTextures::create(gpu(), tables);
  ASSERT_TRUE(tex.ok()) << tex.error().message;

  // Queries: random, plus the periodic seams and the clamped edges.
  Pcg32 rng(42);
  std::vector<glm::vec4> queries;
  for (int i = 0; i < 2000; ++i)
    queries.emplace_back(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
  for (float e : {0.0f, 0.001f, 0.999f, 1.0f}) queries.emplace_back(e, e, e, e);
  struct Header { glm::ivec4 od, scat; } header{tables.opticalDepth.size, tables.scattering.size};
  std::vector<uint8_t> in(sizeof header + queries.size() * sizeof(glm::vec4));
  std::memcpy(in.data(), &header, sizeof header);
  std::memcpy(in.data() + sizeof header, queries.data(), queries.size() * sizeof(glm::vec4));
  auto qbuf = vk::Buffer::create(gpu(), in.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::DeviceLocal);
  auto rbuf = vk::Buffer::create(gpu(), queries.size() * sizeof(glm::vec4), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                 vk::Buffer::Memory::DeviceLocal);
  ASSERT_TRUE(qbuf.ok() && rbuf.ok());
  ASSERT_TRUE(qbuf->upload(gpu(), in.data(), in.size()).ok());
  constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
  const vk::BindingDecl decls[] = {{CLOUD_BINDING_OD, kSampled},
                                   {CLOUD_BINDING_SCAT, kSampled},
                                   {CLOUD_BINDING_SCAT_MULTIPLE, kSampled},
                                   {CLOUD_BINDING_QUERIES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                   {CLOUD_BINDING_RESULTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
  const vk::Bind binds[] = {vk::Bind::sampled(CLOUD_BINDING_OD, tex->opticalDepth(), tex->opticalDepthSampler()),
                            vk::Bind::sampled(CLOUD_BINDING_SCAT, tex->scattering(), tex->scatteringSampler()),
                            vk::Bind::sampled(CLOUD_BINDING_SCAT_MULTIPLE, tex->multipleScattering(), tex->scatteringSampler()),
                            vk::Bind::buffer_(CLOUD_BINDING_QUERIES, *qbuf), vk::Bind::buffer_(CLOUD_BINDING_RESULTS, *rbuf)};
  const std::vector<glm::vec4> results = runQueries("lut/lookup_test.comp", decls, binds, *rbuf, queries.size());
  ASSERT_EQ(results.size(), queries.size());

  // Hardware filtering computes its weights in fixed point (Vulkan requires >= 4 sub-texel
  // bits; lavapipe has 8): an interpolated value may be off by ~1/256 of the step between the
  // texels it blends. Bound: 1/128 of each table's largest value, absolute.
  double odMax = 0, ssMax = 0, msMax = 0;
  for (auto& v : cpu.opticalDepth.texels) odMax = std::max(odMax, double(v.x));
  for (float v : cpu.scattering.single) ssMax = std::max(ssMax, double(v));
  for (float v : cpu.scattering.multiple) msMax = std::max(msMax, double(v));
  const double kFilterFraction = 1.0 / 128.0;
  double worstOd = 0, worstSs = 0, worstMs = 0;
  for (size_t i = 0; i < queries.size(); ++i) {
    const glm::dvec4 q(queries[i]);
    const glm::dvec2 od = cpu.opticalDepth.interpolate(q);
    const glm::dvec2 sc = cpu.scattering.interpolate(glm::dvec3(q), q.w * (cpu.scattering.size.w - 1));
    worstOd = std::max(worstOd, std::abs(results[i].x - od.x));  // the GPU texture holds the mean density only
    worstSs = std::max(worstSs, std::abs(results[i].z - sc.x));
    worstMs = std::max(worstMs, std::abs(results[i].w - sc.y));
  }
  std::printf("lookup vs CPU: od %.3g (of %.3g), single %.3g (of %.3g), multiple %.3g (of %.3g)\n", worstOd, odMax,
              worstSs, ssMax, worstMs, msMax);
  EXPECT_LT(worstOd, kFilterFraction * odMax);
  EXPECT_LT(worstSs, kFilterFraction * ssMax);
  EXPECT_LT(worstMs, kFilterFraction * msMax);
}

// The particles' billowed outlines are the same on the GPU as in the CPU's double precision:
// the lattice hash is integer (exact), so only the float interpolation differs, by a few float
// ulps of the [0, 1] noise (kNoiseUlps), unless a point falls within float rounding of a lattice
// plane, where the noise is continuous anyway.
TEST_F(LutGpu, OutlineNoiseMatchesTheCpu) {
  Pcg32 rng(9);
  std::vector<glm::vec4> queries;
  for (int i = 0; i < 4096; ++i) {
    glm::dvec3 d(2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0);
    if (glm::length(d) < 1e-3) continue;
    d = glm::normalize(d);
    queries.emplace_back(glm::vec3(d), float(uint32_t(rng.uniform() * 16777215.0)));
  }
  const size_t bytes = queries.size() * sizeof(glm::vec4);
  auto qbuf = vk::Buffer::create(gpu(), bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::DeviceLocal);
  auto rbuf = vk::Buffer::create(gpu(), bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::DeviceLocal);
  ASSERT_TRUE(qbuf.ok() && rbuf.ok());
  ASSERT_TRUE(qbuf->upload(gpu(), queries.data(), bytes).ok());
  const vk::BindingDecl decls[] = {{CLOUD_BINDING_QUERIES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                   {CLOUD_BINDING_RESULTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
  const vk::Bind binds[] = {vk::Bind::buffer_(CLOUD_BINDING_QUERIES, *qbuf), vk::Bind::buffer_(CLOUD_BINDING_RESULTS, *rbuf)};
  const std::vector<glm::vec4> results = runQueries("clouds/silhouette_test.comp", decls, binds, *rbuf, queries.size());
  ASSERT_EQ(results.size(), queries.size());
  constexpr double kNoiseUlps = 64.0 * 1.2e-7;
  double worstNoise = 0.0, worstCoverage = 0.0;
  for (size_t i = 0; i < queries.size(); ++i) {
    const double n = clouds::outline::silhouetteNoise(glm::dvec3(glm::vec3(queries[i])), uint32_t(queries[i].w));
    worstNoise = std::max(worstNoise, std::abs(double(results[i].x) - n));
    const double c = clouds::outline::silhouetteCoverage(0.3, n, clouds::outline::SIL_SOFTNESS, 1.0);
    worstCoverage = std::max(worstCoverage, std::abs(double(results[i].y) - c));
  }
  std::printf("outline noise, GPU vs CPU over %zu directions: noise %.3g, coverage %.3g\n", queries.size(), worstNoise,
              worstCoverage);
  EXPECT_LT(worstNoise, kNoiseUlps);
  // The coverage's slope is at most 1.5 / SIL_SOFTNESS x SIL_DEPTH per unit of noise.
  EXPECT_LT(worstCoverage, kNoiseUlps * 1.5 / clouds::outline::SIL_SOFTNESS * clouds::outline::SIL_DEPTH + 1e-6);
}

TEST_F(LutGpu, ParticleRenderMatchesTheCpuPath) {
  const CloudLutTables tables = smallTables();
  const CloudLutTables cpu = roundedToHalf(tables);
  auto tex = CloudLutTextures::create(gpu(), tables);
  ASSERT_TRUE(tex.ok());
  gpu::ParticleRenderParams p{};
  const int w = 48, h = 32;
  p.cameraPosition_m = glm::vec4(0, 0, 40, 0);  // orthographic
  p.cameraForward = glm::vec4(0, 0, -1, 0);
  p.cameraRight = glm::vec4(1, 0, 0, 0);
  p.cameraUp = glm::vec4(0, 1, 0, 0);
  p.projection = glm::vec4(15.0f * w / h, 15.0f, float(w), float(h));
  const float radius = 10.0f, sigma = 0.3f;  // optical radius 3
  p.sphere = glm::vec4(0, 0, 0, radius);
  p.medium = glm::vec4(sigma, 0.9f, 0.0f, float(tables.scattering.minOpticalRadius));
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.3, 0.5, -0.8));
  p.toSun = glm::vec4(glm::vec3(toSun), 0.0f);
  p.scatSize = glm::vec4(tables.scattering.size);
  auto img = renderParticle(gpu(), *tex, p);
  ASSERT_TRUE(img.ok()) << img.error().message;
  int inside = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double nx = 2.0 * (x + 0.5) / w - 1.0, ny = 1.0 - 2.0 * (y + 0.5) / h;
      const glm::dvec3 o(nx * 15.0 * w / h, ny * 15.0, 40.0), d(0, 0, -1);
      const glm::dvec2 hit = ref::raySphere(o, d, radius);
      const float* g = img->total.pixel(x, y);
      if (hit.x > hit.y) {
        EXPECT_EQ(g[3], 0.0f) << "background is empty";
        continue;
      }
      ++inside;
      const glm::dvec3 start = glm::normalize((o + d * hit.x) / double(radius));
      const glm::dvec3 unit = ref::scatUnitFromRay(start, d, toSun);
      const glm::dvec2 s = cpu.scattering.interpolate(unit, ref::scatLevel(sigma * radius, tables.scattering.minOpticalRadius));
      const double single = s.x * ref::henyeyGreenstein(0.9, glm::dot(toSun, d));
      const double expected = single + s.y;
      EXPECT_NEAR(g[0], expected, 2e-2 * expected + 1e-4) << x << "," << y;
      EXPECT_NEAR(g[3], 1.0 - std::exp(-sigma * (hit.y - hit.x)), 1e-4);
      EXPECT_NEAR(img->single.pixel(x, y)[0] + img->multiple.pixel(x, y)[0], g[0], 1e-5 * (1 + g[0]));
    }
  EXPECT_GT(inside, w * h / 6);  // the sphere covers pi 10^2 of the 45 x 30 m frame
}

}  // namespace
}  // namespace cumulus::lut
