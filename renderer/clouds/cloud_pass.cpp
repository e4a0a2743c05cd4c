#include "clouds/cloud_pass.hpp"

#include <cstring>

namespace cumulus::clouds {
namespace {
// Bindings of shaders/clouds/common.glsl (and lut/common.glsl for the LUTs).
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorageImage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
constexpr vk::BindingDecl kParticleBindings[] = {
    {CLOUD_BINDING_OD, kSampled},          {CLOUD_BINDING_SCAT, kSampled},
    {6, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {7, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
    {8, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER}, {9, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
    {10, kStorageImage},                    {11, kStorageImage},
    {12, kStorageImage},                    {13, kStorageImage}};
constexpr vk::BindingDecl kCompositeBindings[] = {{0, kStorageImage}, {1, kStorageImage}, {2, kStorageImage}};
constexpr VkFormat kCloudFormat = VK_FORMAT_R16G16B16A16_SFLOAT;  // blendable on every device
}  // namespace

Result<std::unique_ptr<CloudPass>> CloudPass::create(vk::Context& ctx) {
  std::unique_ptr<CloudPass> p(new CloudPass(ctx));
  vk::GraphicsState state;
  // The triangles wind counter-clockwise seen from outside in world space; Vulkan's y-down
  // framebuffer mirrors that, so "back" faces are the near ones: culling them draws each box's
  // far faces, which also cover the screen when the camera is inside the box.
  state.cullMode = VK_CULL_MODE_BACK_BIT;
  state.premultipliedBlend = true;
  CUMULUS_ASSIGN(p->particles_, vk::Program::graphics(ctx, "clouds/particles.vert", "clouds/particles.frag",
                                                      kParticleBindings, 0, kCloudFormat, state));
  CUMULUS_ASSIGN(p->composite_, vk::Program::compute(ctx, "clouds/composite.comp", kCompositeBindings, 0));
  CUMULUS_ASSIGN(p->frameBuffer_, vk::Buffer::create(ctx, sizeof(lut::gpu::CloudFrameParams), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                                     vk::Buffer::Memory::HostVisible));
  return p;
}

Status CloudPass::upload(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                         vk::Extent3 size) {
  const VkDeviceSize bytes = std::max<VkDeviceSize>(1, particles.size()) * sizeof(lut::gpu::CloudParticle);
  if (!particleBuffer_.get() || particleBuffer_.size() < bytes) {
    particleBuffer_ = vk::Buffer();
    CUMULUS_ASSIGN(particleBuffer_, vk::Buffer::create(ctx_, bytes * 2, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                       vk::Buffer::Memory::HostVisible));
  }
  if (!particles.empty()) std::memcpy(particleBuffer_.mapped(), particles.data(), particles.size() * sizeof(particles[0]));
  std::memcpy(frameBuffer_.mapped(), &frame, sizeof frame);
  count_ = uint32_t(particles.size());
  if (!cloudTarget_.get() || cloudTarget_.extent().width != size.width || cloudTarget_.extent().height != size.height) {
    cloudTarget_ = vk::Image();
    CUMULUS_ASSIGN(cloudTarget_, vk::Image::create(ctx_, size, kCloudFormat,
                                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT));
  }
  return {};
}

Status CloudPass::record(VkCommandBuffer cmd, const lut::CloudLutTextures& luts, const atmosphere::Atmosphere& atm,
                         const vk::Image& sky, const vk::Image& out, vk::GpuTimer* timer) {
  using vk::Bind;
  // A fresh arena per frame: the particle buffer may have been replaced.
  CUMULUS_ASSIGN(arena_, vk::DescriptorArena::create(ctx_, 2));
  const Bind pb[] = {Bind::sampled(CLOUD_BINDING_OD, luts.opticalDepth(), luts.opticalDepthSampler()),
                     Bind::sampled(CLOUD_BINDING_SCAT, luts.scattering(), luts.scatteringSampler()),
                     Bind::buffer_(6, particleBuffer_),
                     Bind::buffer_(7, frameBuffer_),
                     Bind::buffer_(8, atm.paramsBuffer()),
                     Bind::buffer_(9, atm.frameBuffer()),
                     Bind::storageImage(10, atm.transmittance()),
                     Bind::storageImage(11, atm.irradiance()),
                     Bind::storageImage(12, atm.aerialInscatter()),
                     Bind::storageImage(13, atm.aerialTransmittance())};
  CUMULUS_ASSIGN(VkDescriptorSet particleSet, arena_.set(ctx_, particles_, pb));
  const Bind cb[] = {Bind::storageImage(0, sky), Bind::storageImage(1, cloudTarget_), Bind::storageImage(2, out)};
  CUMULUS_ASSIGN(VkDescriptorSet compositeSet, arena_.set(ctx_, composite_, cb));

  const vk::Extent3 e = out.extent();
  if (timer) timer->begin(cmd, "clouds.particles");
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
              VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
              VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT);
  // Cleared: transparent (0, 0, 0, 0).
  vk::beginColorRendering(cmd, cloudTarget_, VK_ATTACHMENT_LOAD_OP_CLEAR);
  if (count_ > 0) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, particles_.pipeline());
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, particles_.layout(), 0, 1, &particleSet, 0, nullptr);
    vkCmdDraw(cmd, 36, count_, 0, 0);  // instance order is the back-to-front order
  }
  vkCmdEndRendering(cmd);
  if (timer) timer->end(cmd);
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
              VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
  if (timer) timer->begin(cmd, "clouds.composite");
  vk::dispatch(cmd, composite_, compositeSet, nullptr, 0, {e.width, e.height, 1}, {8, 8, 1});
  if (timer) timer->end(cmd);
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
  return {};
}

}  // namespace cumulus::clouds
