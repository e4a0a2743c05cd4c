#include "lut/cloud_lut_gpu.hpp"

#include <cstring>
#include <glm/gtc/packing.hpp>

#include "lut/particle_lib.hpp"

namespace cumulus::lut {

Result<CloudLutTextures> CloudLutTextures::create(vk::Context& ctx, const CloudLutTables& t) {
  CloudLutTextures out;
  out.odSize_ = t.opticalDepth.size;
  out.scatSize_ = t.scattering.size;
  out.minOpticalRadius_ = t.scattering.minOpticalRadius;
  const VkImageUsageFlags usage = VK_IMAGE_USAGE_SAMPLED_BIT;

  const glm::ivec3 ops = ref::odPackedSize(out.odSize_);
  const std::vector<uint16_t> od = t.opticalDepth.packedMeanDensityHalf();
  CUMULUS_ASSIGN(out.od_, vk::Image::create(ctx, {uint32_t(ops.x), uint32_t(ops.y), uint32_t(ops.z)}, VK_FORMAT_R16_SFLOAT, usage, true));
  CUMULUS_TRY(out.od_.upload(ctx, od.data(), od.size() * sizeof(uint16_t)));

  const glm::ivec3 sps = ref::scatPackedSize(out.scatSize_);
  std::vector<uint16_t> single(size_t(sps.x) * sps.y * sps.z), multiple(single.size());
  const glm::ivec4 m = out.scatSize_;
  for (int l = 0; l < m.w; ++l)
    for (int z = 0; z < m.z; ++z)
      for (int y = 0; y < m.y; ++y)
        for (int x = 0; x < m.x; ++x) {
          const size_t src = t.scattering.index(x, y, z, l);
          const size_t o = (size_t(l * m.z + z) * sps.y + y) * sps.x + x;
          single[o] = glm::packHalf1x16(t.scattering.single[src]);
          multiple[o] = glm::packHalf1x16(t.scattering.multiple[src]);
        }
  const vk::Extent3 scatExtent{uint32_t(sps.x), uint32_t(sps.y), uint32_t(sps.z)};
  CUMULUS_ASSIGN(out.scat_, vk::Image::create(ctx, scatExtent, VK_FORMAT_R16_SFLOAT, usage, true));
  CUMULUS_TRY(out.scat_.upload(ctx, single.data(), single.size() * sizeof(uint16_t)));
  CUMULUS_ASSIGN(out.multipleScat_, vk::Image::create(ctx, scatExtent, VK_FORMAT_R16_SFLOAT, usage, true));
  CUMULUS_TRY(out.multipleScat_.upload(ctx, multiple.data(), multiple.size() * sizeof(uint16_t)));

  // Optical depth: start azimuth (v) is periodic; a, c are clamped inside their blocks by the lookup.
  CUMULUS_ASSIGN(out.odSampler_, vk::createLinearSampler(ctx, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                         VK_SAMPLER_ADDRESS_MODE_REPEAT, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE));
  CUMULUS_ASSIGN(out.scatSampler_, vk::createLinearSampler(ctx, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                           VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                           VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE));
  return out;
}

Result<ParticleRender> renderParticle(vk::Context& ctx, const CloudLutTextures& luts, const gpu::ParticleRenderParams& params) {
  const uint32_t w = uint32_t(params.projection.z), h = uint32_t(params.projection.w);
  constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
  const vk::BindingDecl decls[] = {{CLOUD_BINDING_SCAT, kSampled},
                                   {CLOUD_BINDING_SCAT_MULTIPLE, kSampled},
                                   {CLOUD_BINDING_OD, kSampled},
                                   {CLOUD_BINDING_PARAMS, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                   {CLOUD_BINDING_OUTPUT, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}};
  CUMULUS_ASSIGN(vk::Program program, vk::Program::compute(ctx, "lut/particle.comp", decls, 0));
  CUMULUS_ASSIGN(vk::Buffer ubo, vk::Buffer::create(ctx, sizeof params, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                                    vk::Buffer::Memory::HostVisible));
  std::memcpy(ubo.mapped(), &params, sizeof params);
  CUMULUS_ASSIGN(vk::Image target, vk::Image::create(ctx, {w, h, 1}, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
  CUMULUS_ASSIGN(vk::DescriptorArena arena, vk::DescriptorArena::create(ctx, 1));
  const vk::Bind binds[] = {vk::Bind::sampled(CLOUD_BINDING_SCAT, luts.scattering(), luts.scatteringSampler()),
                            vk::Bind::sampled(CLOUD_BINDING_SCAT_MULTIPLE, luts.multipleScattering(), luts.scatteringSampler()),
                            vk::Bind::sampled(CLOUD_BINDING_OD, luts.opticalDepth(), luts.opticalDepthSampler()),
                            vk::Bind::buffer_(CLOUD_BINDING_PARAMS, ubo),
                            vk::Bind::storageImage(CLOUD_BINDING_OUTPUT, target)};
  CUMULUS_ASSIGN(VkDescriptorSet set, arena.set(ctx, program, binds));
  CUMULUS_TRY(ctx.submitAndWait([&](VkCommandBuffer cmd) {
    vk::fullBarrier(cmd);
    vk::dispatch(cmd, program, set, nullptr, 0, {w, h, 1}, {CLOUD_LOCAL_SIZE, CLOUD_LOCAL_SIZE, 1});
    vk::fullBarrier(cmd);
  }));
  CUMULUS_ASSIGN(auto bytes, target.readback(ctx));
  std::vector<float> px(bytes.size() / sizeof(float));
  std::memcpy(px.data(), bytes.data(), bytes.size());
  ParticleRender out{image::FloatImage(int(w), int(h)), image::FloatImage(int(w), int(h)), image::FloatImage(int(w), int(h))};
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    const float* s = &px[4 * i];
    for (int c = 0; c < 3; ++c) {
      out.total.rgba[4 * i + c] = s[0];
      out.single.rgba[4 * i + c] = s[1];
      out.multiple.rgba[4 * i + c] = s[2];
    }
    out.total.rgba[4 * i + 3] = out.single.rgba[4 * i + 3] = out.multiple.rgba[4 * i + 3] = s[3];
  }
  return out;
}

}  // namespace cumulus::lut
