#pragma once
// The cloud frame's GPU passes (this stage: particles shaded from the reference-particle LUTs,
// blended back to front with premultiplied alpha, composited over the sky).
#include <memory>
#include <vector>

#include "atmosphere/atmosphere.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "vk/pipeline.hpp"
#include "vk/timer.hpp"

namespace cumulus::clouds {

class CloudPass {
 public:
  static Result<std::unique_ptr<CloudPass>> create(vk::Context& ctx);

  // Records the particles uploaded last (back to front) over `sky` into `out` (both
  // R32G32B32A32_SFLOAT, same size). The atmosphere's per-frame tables must be current.
  Status record(VkCommandBuffer cmd, const lut::CloudLutTextures& luts, const atmosphere::Atmosphere& atm,
                const vk::Image& sky, const vk::Image& out, vk::GpuTimer* timer);

  // Uploads per-frame data; call before recording render().
  Status upload(const std::vector<lut::gpu::CloudParticle>& particles, const lut::gpu::CloudFrameParams& frame,
                vk::Extent3 size);

 private:
  explicit CloudPass(vk::Context& ctx) : ctx_(ctx) {}
  vk::Context& ctx_;
  vk::Program particles_, composite_;
  vk::Buffer particleBuffer_, frameBuffer_;
  vk::Image cloudTarget_;
  vk::DescriptorArena arena_;
  uint32_t count_ = 0;
};

}  // namespace cumulus::clouds
