#include "clouds/cloud_pass.hpp"

#include <cstring>

#include <glm/gtc/packing.hpp>

#include "clouds/sun_depth_lib.hpp"
#include "clouds/tiles.hpp"

namespace cumulus::clouds {
namespace {
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorageImage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
constexpr VkDescriptorType kInput = VK_DESCRIPTOR_TYPE_INPUT_ATTACHMENT;
#define CLOUD_PARTICLE_BINDINGS                                                                             \
  {CLOUD_BINDING_OD, kSampled}, {CLOUD_BINDING_SCAT, kSampled}, {CLOUD_BINDING_SCAT_MULTIPLE, kSampled},    \
      {CLOUD_BINDING_PARTICLES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},                                          \
      {CLOUD_BINDING_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},                                              \
      {CLOUD_BINDING_ATMOSPHERE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},                                         \
      {CLOUD_BINDING_SKY_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER}, {CLOUD_BINDING_TRANSMITTANCE, kStorageImage}, \
      {CLOUD_BINDING_IRRADIANCE, kStorageImage}, {CLOUD_BINDING_AERIAL_INSCATTER, kStorageImage},             \
      {CLOUD_BINDING_AERIAL_TRANSMITTANCE, kStorageImage}, {CLOUD_BINDING_PARTICLE_LIGHT, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, \
      {CLOUD_BINDING_VISIBLE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {CLOUD_BINDING_SUN_DEPTH, kStorageImage},     \
      {CLOUD_BINDING_SUN_GRID, kStorageImage}
constexpr vk::BindingDecl kParticleBindings[] = {CLOUD_PARTICLE_BINDINGS};
constexpr vk::BindingDecl kVolumeParticleBindings[] = {CLOUD_PARTICLE_BINDINGS,
                                                       {CLOUD_BINDING_LAYER_EXTENT, kInput},
                                                       {CLOUD_BINDING_LAYER_RADIANCE, kInput},
                                                       {CLOUD_BINDING_BEHIND, kInput}};
constexpr vk::BindingDecl kBlendBindings[] = {CLOUD_PARTICLE_BINDINGS,
                                              {CLOUD_BINDING_TILE_OFFSETS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                              {CLOUD_BINDING_TILE_PARTICLES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                              {CLOUD_BINDING_TILE_CLOUDS, kStorageImage},
                                              {CLOUD_BINDING_TILE_DEPTH, kStorageImage}};
constexpr vk::BindingDecl kCullBindings[] = {CLOUD_PARTICLE_BINDINGS, {CLOUD_BINDING_DRAW, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
#undef CLOUD_PARTICLE_BINDINGS
constexpr vk::BindingDecl kCompositeBindings[] = {{CLOUD_COMPOSITE_SKYVIEW, kStorageImage},
                                                  {CLOUD_COMPOSITE_CLOUDS, kStorageImage},
                                                  {CLOUD_COMPOSITE_OUT, kStorageImage},
                                                  {CLOUD_COMPOSITE_DEPTH, kStorageImage},
                                                  {CLOUD_COMPOSITE_ATMOSPHERE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                                  {CLOUD_COMPOSITE_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                                  {CLOUD_COMPOSITE_TRANSMITTANCE, kStorageImage},
                                                  {CLOUD_COMPOSITE_FLAT_K, kStorageImage},
                                                  {CLOUD_COMPOSITE_FLAT_E, kStorageImage},
                                                  {CLOUD_COMPOSITE_SHAFTS, kStorageImage}};
constexpr vk::BindingDecl kShaftBindings[] = {{CLOUD_SHAFT_ATMOSPHERE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                              {CLOUD_SHAFT_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                              {CLOUD_SHAFT_CLOUD_FRAME, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
                                              {CLOUD_SHAFT_AERIAL_INSCATTER, kStorageImage},
                                              {CLOUD_SHAFT_AERIAL_TRANSMITTANCE, kStorageImage},
                                              {CLOUD_SHAFT_SHADOW, kSampled},
                                              {CLOUD_SHAFT_DEPTH, kStorageImage},
                                              {CLOUD_SHAFT_OUT, kStorageImage},
                                              {CLOUD_SHAFT_COVERAGE, kSampled},
                                              {CLOUD_SHAFT_TRANSMITTANCE, kStorageImage},
                                              {CLOUD_SHAFT_IRRADIANCE, kStorageImage},
                                              {CLOUD_SHAFT_FLAT_K, kStorageImage},
                                              {CLOUD_SHAFT_FLAT_E, kStorageImage}};
constexpr vk::BindingDecl kResolveBindings[] = {{CLOUD_RESOLVE_EXTENT, kStorageImage},
                                                {CLOUD_RESOLVE_RADIANCE, kStorageImage},
                                                {CLOUD_RESOLVE_BEHIND, kStorageImage},
                                                {CLOUD_RESOLVE_OUT, kStorageImage},
                                                {CLOUD_RESOLVE_DEPTH, kStorageImage}};
constexpr VkFormat kCloudFormat = VK_FORMAT_R16G16B16A16_SFLOAT;  // blendable on every device
// The open layer's distances need float: half has 3 significant digits, metres go to 40 km.
constexpr VkFormat kLayerFormat = VK_FORMAT_R32G32B32A32_SFLOAT;

// Grows a host-visible storage buffer to hold `bytes` (at least 1) and copies them in.
Status fillBuffer(vk::Context& ctx, vk::Buffer& buffer, const void* data, size_t bytes) {
  const VkDeviceSize need = std::max<VkDeviceSize>(bytes, 4);
  if (!buffer.get() || buffer.size() < need) {
    buffer = vk::Buffer();
    CUMULUS_ASSIGN(buffer, vk::Buffer::create(ctx, need * 2, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::HostVisible));
  }
  if (bytes) std::memcpy(buffer.mapped(), data, bytes);
  return {};
}
}  // namespace

const char* toString(BlendPath path) {
  switch (path) {
    case BlendPath::Auto: return "auto";
    case BlendPath::RasterOrder: return "raster-order";
    case BlendPath::Compute: return "compute";
  }
  return "?";
}

Result<BlendPath> parseBlendPath(const std::string& name) {
  for (BlendPath p : {BlendPath::Auto, BlendPath::RasterOrder, BlendPath::Compute})
    if (name == toString(p)) return p;
  return makeError(ErrorKind::InvalidArgument, "unknown cloud blend path '" + name + "' (auto, raster-order, compute)");
}

Result<std::unique_ptr<CloudPass>> CloudPass::create(vk::Context& ctx, BlendPath path) {
  std::unique_ptr<CloudPass> p(new CloudPass(ctx));
  if (path == BlendPath::RasterOrder && !ctx.rasterOrderColorAccess())
    return makeError(ErrorKind::Unsupported, "the raster-order cloud blend path needs rasterizationOrderColorAttachmentAccess "
                                             "(VK_EXT_rasterization_order_attachment_access), which this device lacks");
  p->path_ = path == BlendPath::Auto ? (ctx.rasterOrderColorAccess() ? BlendPath::RasterOrder : BlendPath::Compute) : path;
  vk::GraphicsState state;
  // Every proxy triangle is wound as a face turned away from the camera (lib/particle.glsl: the
  // silhouette polygon's fan, and the clip-space rectangle drawn near or inside a particle), which
  // is a back face with counter-clockwise front faces: culling the front faces keeps them all and
  // drops nothing else (ProxyGeometry.* and CloudsGpu.CameraInsideOrNearAParticle).
  state.cullMode = VK_CULL_MODE_FRONT_BIT;
  state.premultipliedBlend = true;
  CUMULUS_ASSIGN(p->particles_, vk::Program::graphics(ctx, "clouds/particles.vert", "clouds/particles.frag",
                                                      kParticleBindings, 0, kCloudFormat, state));
  CUMULUS_ASSIGN(p->composite_, vk::Program::compute(ctx, "clouds/composite.comp", kCompositeBindings, sizeof(uint32_t)));
  CUMULUS_ASSIGN(p->light_, vk::Program::compute(ctx, "clouds/light.comp", kParticleBindings, sizeof(uint32_t)));
  CUMULUS_ASSIGN(p->cull_, vk::Program::compute(ctx, "clouds/cull.comp", kCullBindings, sizeof(uint32_t)));
  CUMULUS_ASSIGN(p->linearClampSampler_, vk::createLinearSampler(ctx, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                              VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                              VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE));
  CUMULUS_ASSIGN(p->shafts_, vk::Program::compute(ctx, "clouds/shafts.comp", kShaftBindings, sizeof(uint32_t)));
  CUMULUS_ASSIGN(p->drawBuffer_, vk::Buffer::create(ctx, sizeof(VkDrawIndirectCommand),
                                                    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT,
                                                    vk::Buffer::Memory::DeviceLocal));
  CUMULUS_ASSIGN(p->frameBuffer_, vk::Buffer::create(ctx, sizeof(lut::gpu::CloudFrameParams), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                                     vk::Buffer::Memory::HostVisible));
  if (p->path_ == BlendPath::Compute) {
    CUMULUS_ASSIGN(p->blend_, vk::Program::compute(ctx, "clouds/blend.comp", kBlendBindings, 0));
  } else {
    CUMULUS_ASSIGN(p->layerPass_, vk::FeedbackRenderPass::create(ctx, kLayerFormat, CLOUD_LAYER_ATTACHMENTS));
    vk::GraphicsState vs;
    vs.cullMode = VK_CULL_MODE_FRONT_BIT;
    vs.renderPass = p->layerPass_.get();
    vs.colorAttachmentCount = CLOUD_LAYER_ATTACHMENTS;
    CUMULUS_ASSIGN(p->volumeParticles_, vk::Program::graphics(ctx, "clouds/particles.vert", "clouds/particles_volume.frag",
                                                              kVolumeParticleBindings, 0, kLayerFormat, vs));
    CUMULUS_ASSIGN(p->resolve_, vk::Program::compute(ctx, "clouds/resolve.comp", kResolveBindings, 0));
  }
  return p;
}

Status CloudPass::upload(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                         vk::Extent3 outputSize, int downscale, Blending blending, const CoverageGrid* flatCoverage,
                         const SunShadowMap* shadow, const SunDepthMap* sunDepth, const SunDepthMap* sunDepthFar) {
  if (downscale != 1 && downscale != 2 && downscale != 4)
    return makeError(ErrorKind::InvalidArgument, "cloud downscale must be 1, 2 or 4, got " + std::to_string(downscale));
  // Rounded up: the viewport maps the whole frame onto it either way.
  const vk::Extent3 size{(outputSize.width + uint32_t(downscale) - 1) / uint32_t(downscale),
                         (outputSize.height + uint32_t(downscale) - 1) / uint32_t(downscale), 1};
  // Before any allocation: the particles' grids of sun depth readings must fit in one image.
  const glm::ivec2 gridSize = sundepth::sunGridImageSize(uint32_t(particles.size()));
  if (uint32_t(gridSize.y) > ctx_.properties().limits.maxImageDimension2D)
    return makeError(ErrorKind::InvalidArgument, std::to_string(particles.size()) + " cloud particles need a sun grid image " +
                                                     std::to_string(gridSize.y) + " texels high; this device allows " +
                                                     std::to_string(ctx_.properties().limits.maxImageDimension2D));
  blending_ = blending;
  const VkDeviceSize bytes = std::max<VkDeviceSize>(1, particles.size()) * sizeof(lut::gpu::CloudParticle);
  if (!particleBuffer_.get() || particleBuffer_.size() < bytes) {
    particleBuffer_ = vk::Buffer();
    CUMULUS_ASSIGN(particleBuffer_, vk::Buffer::create(ctx_, bytes * 2, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                       vk::Buffer::Memory::HostVisible));
  }
  // Per-particle buffers written on the device, as large as the particle buffer's capacity.
  const VkDeviceSize capacity = particleBuffer_.size() / sizeof(lut::gpu::CloudParticle);
  if (!lightBuffer_.get() || lightBuffer_.size() < capacity * sizeof(lut::gpu::CloudParticleLight)) {
    lightBuffer_ = vk::Buffer();
    CUMULUS_ASSIGN(lightBuffer_, vk::Buffer::create(ctx_, capacity * sizeof(lut::gpu::CloudParticleLight),
                                                    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::DeviceLocal));
    visibleBuffer_ = vk::Buffer();
    CUMULUS_ASSIGN(visibleBuffer_, vk::Buffer::create(ctx_, capacity * sizeof(uint32_t), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                      vk::Buffer::Memory::DeviceLocal));
  }
  // Each particle's grid of sun depth readings, laid out by the shaders' sunGridNodeTexel.
  if (!sunGrid_.get() || sunGrid_.extent().height < uint32_t(gridSize.y)) {
    sunGrid_ = vk::Image();
    CUMULUS_ASSIGN(sunGrid_, vk::Image::create(ctx_, {uint32_t(gridSize.x), uint32_t(gridSize.y), 1}, VK_FORMAT_R32G32B32A32_SFLOAT,
                                               VK_IMAGE_USAGE_STORAGE_BIT));
  }
  if (!particles.empty()) std::memcpy(particleBuffer_.mapped(), particles.data(), particles.size() * sizeof(particles[0]));
  std::memcpy(frameBuffer_.mapped(), &frame, sizeof frame);
  // The distant flat layer's coverage (a texel of nothing when it is off: the binding stays valid).
  const uint32_t n = flatCoverage ? uint32_t(flatCoverage->size) : 1u;
  if (!coverage_.get() || coverage_.extent().width != n) {
    coverage_ = vk::Image();
    CUMULUS_ASSIGN(coverage_, vk::Image::create(ctx_, {n, n, 1}, VK_FORMAT_R16_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT));
  }
  std::vector<uint16_t> halves(size_t(n) * n, 0);
  if (flatCoverage)
    for (size_t i = 0; i < halves.size(); ++i) halves[i] = glm::packHalf1x16(flatCoverage->values[i]);
  CUMULUS_TRY(coverage_.upload(ctx_, halves.data(), halves.size() * sizeof(uint16_t)));
  // The clouds' shadow for light shafts (a texel of full sun when off).
  const uint32_t ns = shadow ? uint32_t(shadow->size) : 1u;
  if (!shadowMap_.get() || shadowMap_.extent().width != ns) {
    shadowMap_ = vk::Image();
    CUMULUS_ASSIGN(shadowMap_, vk::Image::create(ctx_, {ns, ns, 1}, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT));
  }
  std::vector<uint16_t> shadowHalves(size_t(ns) * ns * 4, 0);
  for (size_t i = 0; i < size_t(ns) * ns; ++i) {
    // Texels no particle covers keep a zero span (not the +-1e9 sentinels, which half floats
    // cannot hold and filtering would spread).
    glm::vec4 t = shadow ? shadow->texels[i] : glm::vec4(1.0f, 0.0f, 0.0f, 0.0f);
    if (t.y > t.z) t.y = t.z = 0.0f;
    for (int c = 0; c < 4; ++c) shadowHalves[4 * i + size_t(c)] = glm::packHalf1x16(t[c]);
  }
  CUMULUS_TRY(shadowMap_.upload(ctx_, shadowHalves.data(), shadowHalves.size() * sizeof(uint16_t)));
  // The sun depth maps, near then far, in one image (sunDepthImageTexels; one empty texel each
  // when there is none: the binding stays valid).
  if (sunDepth && sunDepthFar && sunDepthFar->size != sunDepth->size)
    return makeError(ErrorKind::InvalidArgument, "the far sun depth map must have as many texels as the near one (" +
                                                     std::to_string(sunDepthFar->size) + " vs " + std::to_string(sunDepth->size) + ")");
  const uint32_t nd = sunDepth ? uint32_t(sunDepth->size) : sunDepthFar ? uint32_t(sunDepthFar->size) : 1u;
  if (!sunDepth_.get() || sunDepth_.extent().width != nd) {
    sunDepth_ = vk::Image();
    CUMULUS_ASSIGN(sunDepth_, vk::Image::create(ctx_, {nd, 4 * nd, 1}, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
  }
  const std::vector<glm::vec4> depthTexels = sunDepthImageTexels(sunDepth, sunDepthFar);
  CUMULUS_TRY(sunDepth_.upload(ctx_, depthTexels.data(), depthTexels.size() * sizeof(glm::vec4)));
  const vk::Extent3 shaftSize{std::max(1u, (outputSize.width + CLOUD_SHAFT_DOWNSCALE - 1) / CLOUD_SHAFT_DOWNSCALE),
                              std::max(1u, (outputSize.height + CLOUD_SHAFT_DOWNSCALE - 1) / CLOUD_SHAFT_DOWNSCALE), 1};
  if (!shaftImage_.get() || shaftImage_.extent().width != shaftSize.width || shaftImage_.extent().height != shaftSize.height) {
    shaftImage_ = vk::Image();
    CUMULUS_ASSIGN(shaftImage_, vk::Image::create(ctx_, shaftSize, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
    flatK_ = vk::Image();
    flatE_ = vk::Image();
    CUMULUS_ASSIGN(flatK_, vk::Image::create(ctx_, shaftSize, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
    CUMULUS_ASSIGN(flatE_, vk::Image::create(ctx_, shaftSize, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
  }
  count_ = uint32_t(particles.size());
  if (!cloudTarget_.get() || cloudTarget_.extent().width != size.width || cloudTarget_.extent().height != size.height) {
    cloudTarget_ = vk::Image();
    CUMULUS_ASSIGN(cloudTarget_, vk::Image::create(ctx_, size, kCloudFormat,
                                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT));
    cloudDepth_ = vk::Image();
    CUMULUS_ASSIGN(cloudDepth_, vk::Image::create(ctx_, size, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT));
  }
  if (blending == Blending::Volume && path_ == BlendPath::Compute) CUMULUS_TRY(uploadTiles(particles, frame, size));
  if (blending == Blending::Volume && path_ == BlendPath::RasterOrder &&
      (!layerFramebuffer_ || layerImages_[0].extent().width != size.width || layerImages_[0].extent().height != size.height)) {
    layerFramebuffer_ = vk::UniqueFramebuffer();
    const vk::Image* views[CLOUD_LAYER_ATTACHMENTS];
    for (int i = 0; i < CLOUD_LAYER_ATTACHMENTS; ++i) {
      layerImages_[i] = vk::Image();
      CUMULUS_ASSIGN(layerImages_[i], vk::Image::create(ctx_, size, kLayerFormat,
                                                        VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_INPUT_ATTACHMENT_BIT |
                                                            VK_IMAGE_USAGE_STORAGE_BIT));
      views[i] = &layerImages_[i];
    }
    CUMULUS_ASSIGN(layerFramebuffer_, layerPass_.framebuffer(ctx_, views));
  }
  return {};
}

Result<std::vector<uint32_t>> CloudPass::visibleParticles() const {
  CUMULUS_ASSIGN(auto draw, drawBuffer_.readback(ctx_));
  CUMULUS_ASSIGN(auto list, visibleBuffer_.readback(ctx_));
  VkDrawIndirectCommand cmd;
  std::memcpy(&cmd, draw.data(), sizeof cmd);
  if (size_t(cmd.instanceCount) * sizeof(uint32_t) > list.size())
    return makeError(ErrorKind::Internal, "the particle draw counts more particles than there are");
  std::vector<uint32_t> out(cmd.instanceCount);
  std::memcpy(out.data(), list.data(), out.size() * sizeof(uint32_t));
  return out;
}

Status CloudPass::uploadTiles(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                              vk::Extent3 size) {
  const glm::mat4 clipFromView(frame.clipFromView0, frame.clipFromView1, frame.clipFromView2, frame.clipFromView3);
  const TileLists tiles = binParticles(particles, clipFromView, {int(size.width), int(size.height)}, CLOUD_TILE_SIZE);
  CUMULUS_TRY(fillBuffer(ctx_, tileOffsets_, tiles.offsets.data(), tiles.offsets.size() * sizeof(uint32_t)));
  CUMULUS_TRY(fillBuffer(ctx_, tileParticles_, tiles.particles.data(), tiles.particles.size() * sizeof(uint32_t)));
  return {};
}

void CloudPass::drawParticles(VkCommandBuffer cmd, const vk::Program& program, VkDescriptorSet set) const {
  if (count_ == 0) return;
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, program.pipeline());
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, program.layout(), 0, 1, &set, 0, nullptr);
  vkCmdDrawIndirect(cmd, drawBuffer_.get(), 0, 1, sizeof(VkDrawIndirectCommand));  // the particles in view, in order
}

Status CloudPass::recordVolumeRasterOrder(VkCommandBuffer cmd, VkDescriptorSet particleSet, VkDescriptorSet resolveSet,
                                          vk::GpuTimer* timer) {
  const vk::Extent3 e = cloudTarget_.extent();
  vk::timedPass(timer, cmd, "clouds.particles", [&](VkCommandBuffer c) {
    vk::barrier(c, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT,
                VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT |
                    VK_ACCESS_2_INPUT_ATTACHMENT_READ_BIT);
    // No open layer (tau 0), nothing behind (transmittance 1).
    const VkClearColorValue clear[CLOUD_LAYER_ATTACHMENTS] = {{{0.0f, 0.0f, 0.0f, 0.0f}},
                                                              {{0.0f, 0.0f, 0.0f, 0.0f}},
                                                              {{0.0f, 0.0f, 0.0f, 1.0f}}};
    layerPass_.begin(c, layerFramebuffer_.get(), e, clear);
    drawParticles(c, volumeParticles_, particleSet);
    vkCmdEndRenderPass(c);
  });
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
              VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
  vk::timedPass(timer, cmd, "clouds.resolve", [&](VkCommandBuffer c) {
    vk::dispatch(c, resolve_, resolveSet, nullptr, 0, {e.width, e.height, 1}, {8, 8, 1});
  });
  return {};
}

Status CloudPass::record(VkCommandBuffer cmd, const lut::CloudLutTextures& luts, const atmosphere::Atmosphere& atm,
                         const vk::Image& out, vk::GpuTimer* timer) {
  using vk::Bind;
  const bool volume = blending_ == Blending::Volume;
  // A fresh arena per frame: the particle buffer may have been replaced.
  CUMULUS_ASSIGN(arena_, vk::DescriptorArena::create(ctx_, 6));
  std::vector<Bind> pb = {Bind::sampled(CLOUD_BINDING_OD, luts.opticalDepth(), luts.opticalDepthSampler()),
                          Bind::sampled(CLOUD_BINDING_SCAT, luts.scattering(), luts.scatteringSampler()),
                          Bind::sampled(CLOUD_BINDING_SCAT_MULTIPLE, luts.multipleScattering(), luts.scatteringSampler()),
                          Bind::buffer_(CLOUD_BINDING_PARTICLES, particleBuffer_),
                          Bind::buffer_(CLOUD_BINDING_FRAME, frameBuffer_),
                          Bind::buffer_(CLOUD_BINDING_ATMOSPHERE, atm.paramsBuffer()),
                          Bind::buffer_(CLOUD_BINDING_SKY_FRAME, atm.frameBuffer()),
                          Bind::storageImage(CLOUD_BINDING_TRANSMITTANCE, atm.transmittance()),
                          Bind::storageImage(CLOUD_BINDING_IRRADIANCE, atm.irradiance()),
                          Bind::storageImage(CLOUD_BINDING_AERIAL_INSCATTER, atm.aerialInscatter()),
                          Bind::storageImage(CLOUD_BINDING_AERIAL_TRANSMITTANCE, atm.aerialTransmittance()),
                          Bind::buffer_(CLOUD_BINDING_PARTICLE_LIGHT, lightBuffer_),
                          Bind::buffer_(CLOUD_BINDING_VISIBLE, visibleBuffer_),
                          Bind::storageImage(CLOUD_BINDING_SUN_DEPTH, sunDepth_),
                          Bind::storageImage(CLOUD_BINDING_SUN_GRID, sunGrid_)};
  CUMULUS_ASSIGN(VkDescriptorSet lightSet, arena_.set(ctx_, light_, pb));
  std::vector<Bind> cullBinds = pb;
  cullBinds.push_back(Bind::buffer_(CLOUD_BINDING_DRAW, drawBuffer_));
  CUMULUS_ASSIGN(VkDescriptorSet cullSet, arena_.set(ctx_, cull_, cullBinds));
  const bool compute = volume && path_ == BlendPath::Compute;
  std::vector<Bind> blendBinds = pb;
  if (compute) {
    blendBinds.push_back(Bind::buffer_(CLOUD_BINDING_TILE_OFFSETS, tileOffsets_));
    blendBinds.push_back(Bind::buffer_(CLOUD_BINDING_TILE_PARTICLES, tileParticles_));
    blendBinds.push_back(Bind::storageImage(CLOUD_BINDING_TILE_CLOUDS, cloudTarget_));
    blendBinds.push_back(Bind::storageImage(CLOUD_BINDING_TILE_DEPTH, cloudDepth_));
  }
  if (volume && !compute) {
    pb.push_back(Bind::storageImage(CLOUD_BINDING_LAYER_EXTENT, layerImages_[0]));
    pb.push_back(Bind::storageImage(CLOUD_BINDING_LAYER_RADIANCE, layerImages_[1]));
    pb.push_back(Bind::storageImage(CLOUD_BINDING_BEHIND, layerImages_[2]));
  }
  VkDescriptorSet particleSet = VK_NULL_HANDLE;
  if (compute) {
    CUMULUS_ASSIGN(particleSet, arena_.set(ctx_, blend_, blendBinds));
  } else {
    CUMULUS_ASSIGN(particleSet, arena_.set(ctx_, volume ? volumeParticles_ : particles_, pb));
  }
  const Bind cb[] = {Bind::storageImage(CLOUD_COMPOSITE_SKYVIEW, atm.skyView()),
                     Bind::storageImage(CLOUD_COMPOSITE_CLOUDS, cloudTarget_),
                     Bind::storageImage(CLOUD_COMPOSITE_OUT, out),
                     Bind::storageImage(CLOUD_COMPOSITE_DEPTH, cloudDepth_),
                     Bind::buffer_(CLOUD_COMPOSITE_ATMOSPHERE, atm.paramsBuffer()),
                     Bind::buffer_(CLOUD_COMPOSITE_FRAME, atm.frameBuffer()),
                     Bind::storageImage(CLOUD_COMPOSITE_TRANSMITTANCE, atm.transmittance()),
                     Bind::storageImage(CLOUD_COMPOSITE_FLAT_K, flatK_),
                     Bind::storageImage(CLOUD_COMPOSITE_FLAT_E, flatE_),
                     Bind::storageImage(CLOUD_COMPOSITE_SHAFTS, shaftImage_)};
  CUMULUS_ASSIGN(VkDescriptorSet compositeSet, arena_.set(ctx_, composite_, cb));
  const Bind sb[] = {Bind::buffer_(CLOUD_SHAFT_ATMOSPHERE, atm.paramsBuffer()),
                     Bind::buffer_(CLOUD_SHAFT_FRAME, atm.frameBuffer()),
                     Bind::buffer_(CLOUD_SHAFT_CLOUD_FRAME, frameBuffer_),
                     Bind::storageImage(CLOUD_SHAFT_AERIAL_INSCATTER, atm.aerialInscatter()),
                     Bind::storageImage(CLOUD_SHAFT_AERIAL_TRANSMITTANCE, atm.aerialTransmittance()),
                     Bind::sampled(CLOUD_SHAFT_SHADOW, shadowMap_, linearClampSampler_.get()),
                     Bind::storageImage(CLOUD_SHAFT_DEPTH, cloudDepth_),
                     Bind::storageImage(CLOUD_SHAFT_OUT, shaftImage_),
                     Bind::sampled(CLOUD_SHAFT_COVERAGE, coverage_, linearClampSampler_.get()),
                     Bind::storageImage(CLOUD_SHAFT_TRANSMITTANCE, atm.transmittance()),
                     Bind::storageImage(CLOUD_SHAFT_IRRADIANCE, atm.irradiance()),
                     Bind::storageImage(CLOUD_SHAFT_FLAT_K, flatK_),
                     Bind::storageImage(CLOUD_SHAFT_FLAT_E, flatE_)};
  CUMULUS_ASSIGN(VkDescriptorSet shaftSet, arena_.set(ctx_, shafts_, sb));

  const vk::Extent3 e = out.extent();
  vk::timedPass(timer, cmd, "clouds.light+cull", [&](VkCommandBuffer c) {
    vk::barrier(c, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    vk::dispatch(c, light_, lightSet, &count_, sizeof count_, {std::max(count_, 1u), 1, 1}, {64, 1, 1});
    // The raster paths draw only the particles in view; the compute path's tile lists already
    // leave out the rest.
    if (!compute) vk::dispatch(c, cull_, cullSet, &count_, sizeof count_, {1, 1, 1}, {1, 1, 1});
  });
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT |
                  VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT,
              VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT);
  if (compute) {
    const vk::Extent3 low = cloudTarget_.extent();
    vk::timedPass(timer, cmd, "clouds.particles", [&](VkCommandBuffer c) {
      vk::dispatch(c, blend_, particleSet, nullptr, 0, {low.width, low.height, 1}, {CLOUD_TILE_SIZE, CLOUD_TILE_SIZE, 1});
    });
    vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
  } else if (volume) {
    const Bind rb[] = {Bind::storageImage(CLOUD_RESOLVE_EXTENT, layerImages_[0]),
                       Bind::storageImage(CLOUD_RESOLVE_RADIANCE, layerImages_[1]),
                       Bind::storageImage(CLOUD_RESOLVE_BEHIND, layerImages_[2]),
                       Bind::storageImage(CLOUD_RESOLVE_OUT, cloudTarget_),
                       Bind::storageImage(CLOUD_RESOLVE_DEPTH, cloudDepth_)};
    CUMULUS_ASSIGN(VkDescriptorSet resolveSet, arena_.set(ctx_, resolve_, rb));
    CUMULUS_TRY(recordVolumeRasterOrder(cmd, particleSet, resolveSet, timer));
    vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
  } else {
    vk::timedPass(timer, cmd, "clouds.particles", [&](VkCommandBuffer c) {
      vk::barrier(c, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
                  VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                  VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT);
      // Cleared: transparent (0, 0, 0, 0).
      vk::beginColorRendering(c, cloudTarget_, VK_ATTACHMENT_LOAD_OP_CLEAR);
      drawParticles(c, particles_, particleSet);
      vkCmdEndRendering(c);
    });
    vk::barrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
  }
  // Plain alpha blending keeps no depth: its clouds are taken as in front of the ground.
  const uint32_t hasDepth = volume ? 1u : 0u;
  const vk::Extent3 se = shaftImage_.extent();
  vk::timedPass(timer, cmd, "clouds.shafts+flat", [&](VkCommandBuffer c) {
    vk::dispatch(c, shafts_, shaftSet, &hasDepth, sizeof hasDepth, {se.width, se.height, 1}, {8, 8, 1});
  });
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
  vk::timedPass(timer, cmd, "clouds.composite", [&](VkCommandBuffer c) {
    vk::dispatch(c, composite_, compositeSet, &hasDepth, sizeof hasDepth, {e.width, e.height, 1},
                 {CLOUD_COMPOSITE_GROUP_X, CLOUD_COMPOSITE_GROUP_Y, 1});
  });
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
  return {};
}

}  // namespace cumulus::clouds
