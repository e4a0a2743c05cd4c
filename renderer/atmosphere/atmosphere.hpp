#pragma once
// GPU atmosphere: the precomputed tables (transmittance, multiple scattering, sky irradiance;
// per atmosphere, cached on disk) and the per-frame passes (sky-view table, aerial-perspective
// volume, sky background with the sun disk and the ground).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "atmosphere/gpu_types.hpp"
#include "atmosphere/settings.hpp"
#include "common/blob_cache.hpp"
#include "vk/pipeline.hpp"
#include "vk/resources.hpp"
#include "vk/timer.hpp"

namespace cumulus::atmosphere {

struct PrecomputeReport {
  bool computed = false;         // false: already in memory or loaded from the cache
  bool loadedFromCache = false;
  std::string cacheWarning;      // why a cached file was rejected, if one was
  std::vector<vk::PassTime> passes;  // device time of each table (when computed)
  double wall_ms = 0.0;
};

class Atmosphere {
 public:
  static Result<std::unique_ptr<Atmosphere>> create(vk::Context& ctx, const LutSizes& sizes = {});

  // Makes the precomputed tables those of `params`: kept if they already are, else loaded from
  // `cache` (if given) or computed on the device and stored there.
  Result<PrecomputeReport> prepare(const gpu::AtmosphereParams& params, const BlobCache* cache);

  // Per-frame inputs; must be called before recording the frame passes.
  void setFrame(const gpu::SkyFrameParams& frame);

  // Record the per-frame passes. Each leaves its results visible to every later pass.
  void recordSkyView(VkCommandBuffer cmd, vk::GpuTimer* timer);
  void recordAerial(VkCommandBuffer cmd, vk::GpuTimer* timer);
  // Draws the sky into `target` (R32G32B32A32_SFLOAT colour attachment, GENERAL layout).
  void recordSky(VkCommandBuffer cmd, const vk::Image& target, vk::GpuTimer* timer);

  const LutSizes& sizes() const { return sizes_; }
  const gpu::AtmosphereParams& params() const { return params_; }
  const vk::Image& transmittance() const { return transmittance_; }
  const vk::Image& multiscatter() const { return multiscatter_; }
  const vk::Image& irradiance() const { return irradiance_; }
  const vk::Image& skyView() const { return skyView_; }
  const vk::Image& aerialInscatter() const { return aerialInscatter_; }
  const vk::Image& aerialTransmittance() const { return aerialTransmittance_; }
  const vk::Buffer& paramsBuffer() const { return paramsBuffer_; }  // uniform AtmosphereParams
  const vk::Buffer& frameBuffer() const { return frameBuffer_; }    // uniform SkyFrameParams

  static constexpr VkFormat kFormat = VK_FORMAT_R32G32B32A32_SFLOAT;

 private:
  explicit Atmosphere(vk::Context& ctx) : ctx_(ctx) {}
  Status init(const LutSizes& sizes);
  Status compute(PrecomputeReport& report);
  Result<std::vector<uint8_t>> serialize();
  Status deserialize(const std::vector<uint8_t>& bytes);

  vk::Context& ctx_;
  LutSizes sizes_;
  gpu::AtmosphereParams params_{};
  std::optional<uint64_t> currentKey_;
  vk::Buffer paramsBuffer_, frameBuffer_;
  vk::Image transmittance_, multiscatter_, irradiance_, skyView_, aerialInscatter_, aerialTransmittance_;
  vk::Program transmittanceProgram_, multiscatterProgram_, irradianceProgram_, skyViewProgram_, aerialProgram_, skyProgram_;
  vk::DescriptorArena arena_;
  VkDescriptorSet transmittanceSet_{}, multiscatterSet_{}, irradianceSet_{}, skyViewSet_{}, aerialSet_{}, skySet_{};
};

}  // namespace cumulus::atmosphere
