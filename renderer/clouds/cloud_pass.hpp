#pragma once
// The cloud frame's GPU passes: particles shaded from the reference-particle LUTs, merged by
// volume-aware blending (or plain back-to-front alpha blending, for comparison), composited
// over the sky.
#include <memory>
#include <string>
#include <vector>

#include "atmosphere/atmosphere.hpp"
#include "clouds/field.hpp"
#include "clouds/shadow.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "shared/cloud_bindings.h"
#include "vk/pipeline.hpp"
#include "vk/timer.hpp"

namespace cumulus::clouds {

enum class Blending {
  Volume,  // volume-aware: overlapping particles merge as one medium (lib/volume_blend.glsl)
  Alpha,   // plain premultiplied "over", back to front
};

// How volume-aware blending runs on the device.
enum class BlendPath {
  Auto,         // RasterOrder where the device has it, else Compute
  RasterOrder,  // particles rasterized, each fragment merging into attachments read in
                // rasterization order (VK_EXT_rasterization_order_attachment_access)
  Compute,      // portable: one invocation per pixel walks its screen tile's ordered list
};
const char* toString(BlendPath path);
Result<BlendPath> parseBlendPath(const std::string& name);  // "auto", "raster-order", "compute"

class CloudPass {
 public:
  static Result<std::unique_ptr<CloudPass>> create(vk::Context& ctx, BlendPath path = BlendPath::Auto);
  BlendPath path() const { return path_; }  // never Auto

  // After a raster-path record(): the indices of the particles the device found in view, in
  // draw order (reads the compaction back; for tests).
  Result<std::vector<uint32_t>> visibleParticles() const;

  // Records the particles uploaded last (back to front) and the sky behind them into `out`
  // (R32G32B32A32_SFLOAT, the output size). The atmosphere's per-frame tables (sky view,
  // aerial perspective) must be recorded before.
  Status record(VkCommandBuffer cmd, const lut::CloudLutTextures& luts, const atmosphere::Atmosphere& atm,
                const vk::Image& out, vk::GpuTimer* timer);

  // Uploads per-frame data; call before recording render().
  // The particles are drawn at 1/downscale (1, 2 or 4) of outputSize and upsampled.
  // flatCoverage: the distant flat layer's coverage (frame.flatLayer and coverageMap describe
  // it), or null when it is off; shadow: the clouds' shadow for light shafts (frame.shafts and
  // shadowAxis* describe it), or null; sunDepth: the sun depth map (frame.sunDepth, on the
  // shadow map's axes), or null (frame.sunDepth.w must then be 0); sunDepthFar: the coarser map
  // beyond it (frame.sunDepthFar), with as many texels, or null (frame.sunDepthFar.w = 0).
  Status upload(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                vk::Extent3 outputSize, int downscale, Blending blending, const CoverageGrid* flatCoverage = nullptr,
                const SunShadowMap* shadow = nullptr, const SunDepthMap* sunDepth = nullptr,
                const SunDepthMap* sunDepthFar = nullptr);

  // The premultiplied (radiance, opacity) of the clouds at the particles' resolution, after
  // record() (RGBA16F).
  const vk::Image& clouds() const { return cloudTarget_; }
  const vk::Image& sunGrid() const { return sunGrid_; }  // for tests: its size follows the particle count

 private:
  explicit CloudPass(vk::Context& ctx) : ctx_(ctx) {}
  Status recordVolumeRasterOrder(VkCommandBuffer cmd, VkDescriptorSet particleSet, VkDescriptorSet resolveSet,
                                 vk::GpuTimer* timer);
  // Binds `program` (a particle pipeline) and draws the compacted particles in view.
  void drawParticles(VkCommandBuffer cmd, const vk::Program& program, VkDescriptorSet set) const;
  Status uploadTiles(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                     vk::Extent3 size);

  vk::Context& ctx_;
  vk::Program particles_, composite_, light_, cull_;
  vk::Buffer particleBuffer_, frameBuffer_, lightBuffer_, visibleBuffer_, drawBuffer_;
  vk::Image sunGrid_;  // CLOUD_SUN_GRID^2 sun depth readings per particle (light.comp, writeSunGrid; sunGridNodeTexel)
  vk::Image cloudTarget_, cloudDepth_;  // at the particles' resolution
  vk::Image coverage_, shadowMap_, shaftImage_, sunDepth_;
  vk::Image flatK_, flatE_;  // the distant flat layer at the shafts' resolution (shafts.comp)
  vk::Program shafts_;
  vk::UniqueSampler linearClampSampler_;
  vk::DescriptorArena arena_;
  uint32_t count_ = 0;
  Blending blending_ = Blending::Volume;
  // Volume-aware blending in rasterization order.
  vk::FeedbackRenderPass layerPass_;
  vk::Program volumeParticles_, resolve_;
  vk::Image layerImages_[CLOUD_LAYER_ATTACHMENTS];
  vk::UniqueFramebuffer layerFramebuffer_;
  BlendPath path_ = BlendPath::Compute;
  // Volume-aware blending in compute.
  vk::Program blend_;
  vk::Buffer tileOffsets_, tileParticles_;
};

}  // namespace cumulus::clouds
