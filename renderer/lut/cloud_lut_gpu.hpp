#pragma once
// The reference-particle LUTs on the GPU (3D textures, sampled with hardware filtering) and
// the single-particle render that shades through them.
#include "image/image.hpp"
#include "lut/cloud_luts.hpp"
#include "shared/prelude.h"
#include "vk/pipeline.hpp"
#include "vk/resources.hpp"

namespace cumulus::lut {

namespace gpu {
CUMULUS_SHADER_TYPES(float)
#include "shared/cloud_types.h"
static_assert(sizeof(ParticleRenderParams) == 9 * 16, "ParticleRenderParams must match std140 (9 vec4)");
static_assert(sizeof(CloudParticle) == 6 * 16, "CloudParticle must match std430 (6 vec4)");
static_assert(sizeof(CloudParticleLight) == 5 * 16, "CloudParticleLight must match std430 (5 vec4)");
static_assert(sizeof(CloudFrameParams) == 17 * 16, "CloudFrameParams must match std140 (17 vec4)");
}  // namespace gpu

class CloudLutTextures {
 public:
  // Uploads the LUTs, packed into 3D (shaders/lib/particle.glsl), as R16_SFLOAT textures of one
  // channel each: the optical depth's mean density, single scattering, multiple scattering. The
  // particle shading reads only the first two (lavapipe: smaller textures, fewer cache misses);
  // clouds/light.comp reads the third.
  static Result<CloudLutTextures> create(vk::Context& ctx, const CloudLutTables& tables);
  const vk::Image& opticalDepth() const { return od_; }
  const vk::Image& scattering() const { return scat_; }  // single scattering
  const vk::Image& multipleScattering() const { return multipleScat_; }
  VkSampler opticalDepthSampler() const { return odSampler_.get(); }
  VkSampler scatteringSampler() const { return scatSampler_.get(); }
  glm::ivec4 opticalDepthSize() const { return odSize_; }
  glm::ivec4 scatteringSize() const { return scatSize_; }
  double minOpticalRadius() const { return minOpticalRadius_; }

 private:
  vk::Image od_, scat_, multipleScat_;
  vk::UniqueSampler odSampler_, scatSampler_;
  glm::ivec4 odSize_{0}, scatSize_{0};
  double minOpticalRadius_ = 0.0;
};

// One sphere of radius_m and extinction sigma_t_per_m (albedo 1) at the origin, lit by a sun
// of irradiance 1 from toSun, seen by the camera of the params (see the README's
// "cumulus particle" section for the exact conventions).
struct ParticleRender {
  image::FloatImage total;     // RGB = radiance per unit sun irradiance, A = opacity
  image::FloatImage single;    // single scattering only (A = opacity)
  image::FloatImage multiple;  // multiple scattering only (A = opacity)
};

Result<ParticleRender> renderParticle(vk::Context& ctx, const CloudLutTextures& luts, const gpu::ParticleRenderParams& params);

}  // namespace cumulus::lut
