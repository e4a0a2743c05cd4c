#pragma once
// The renderer facade: owns the Vulkan context and every pass, turns a RenderRequest into a
// linear HDR image. Not thread-safe: one thread (the render worker) owns a Renderer.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "atmosphere/atmosphere.hpp"
#include "common/blob_cache.hpp"
#include "common/geometry.hpp"
#include "core/request.hpp"
#include "image/image.hpp"
#include "clouds/cloud_pass.hpp"
#include "clouds/field.hpp"
#include "clouds/reference.hpp"
#include "clouds/shadow.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "lut/cloud_luts.hpp"
#include "vk/context.hpp"
#include "vk/timer.hpp"

namespace cumulus {

struct PhaseClock;  // renderer.cpp

struct RendererOptions {
  vk::ContextOptions vulkan;
  std::string cacheDir;  // empty: BlobCache::resolveDir()
  bool useCache = true;  // false: compute tables in memory only
  atmosphere::LutSizes lutSizes;
  // How volume-aware blending runs; Auto also reads $CUMULUS_CLOUD_PATH (auto, raster-order,
  // compute), so any tool can force the portable path on a device that has the fast one.
  clouds::BlendPath cloudBlendPath = clouds::BlendPath::Auto;
  // How RenderOutput::passes are timed (vk/timer.hpp); nullopt: Serial on a CPU device, whose
  // timestamps misplace compute passes, Timestamps on any other.
  std::optional<vk::PassTiming> passTiming = vk::PassTiming::Timestamps;
};

struct RenderOutput {
  image::FloatImage image;             // linear radiance, W m^-2 sr^-1 nm^-1 per RGB channel
  std::vector<vk::PassTime> passes;    // device time per pass (Renderer::passTiming() says how measured)
  atmosphere::PrecomputeReport precompute;
  double wall_ms = 0.0;
};

// What one rendered frame looks at: the camera's orientation (right = forward x up) and the
// tangents of its image's half-extents, at width x height pixels.
struct View {
  CameraBasis basis;
  double tanHalfX = 1.0, tanHalfY = 1.0;
  int width = 1, height = 1;
};

// Called on the rendering thread after each step of a render (a frame, or one cube face) with
// the steps done and the total. Returning false cancels the steps left (the render then fails with
// ErrorKind::Cancelled). The hook may itself render other requests with the same Renderer: a
// render keeps its own state between steps, so long work can interleave with short frames.
using StepHook = std::function<bool(int done, int total)>;

class Renderer {
 public:
  static Result<std::unique_ptr<Renderer>> create(const RendererOptions& options);

  // The image camera.kind asks for: a perspective frame, a cube map (6 faces in OpenEXR's
  // vertical strip) or a latitude-longitude panorama resampled from a cube map (core/environment).
  Result<RenderOutput> render(const RenderRequest& request, const StepHook& hook = {});
  // Steps render() takes: 1 for a perspective frame, 6 for a cube map or panorama.
  static int renderSteps(const RenderRequest& request);
  // One frame of `view` from the request's camera position, sun, atmosphere and clouds.
  Result<RenderOutput> renderView(const RenderRequest& request, const View& view);
  // The request's perspective camera.
  static View perspectiveView(const RenderRequest& request);
  // Fills the cache (and memory) with the precomputed tables of `settings`.
  Result<atmosphere::PrecomputeReport> precompute(const atmosphere::AtmosphereSettings& settings);

  // The reference particle's tables (loaded from the cache or computed on first use; the
  // cloud frame of issue #4 will be their first consumer).
  Result<const lut::CloudLutTables*> cloudLuts(lut::CloudLutReport* report = nullptr);
  // The same for other settings (e.g. other phase functions); the last ones stay in memory (the
  // pointer is valid until the next call with other settings).
  Result<const lut::CloudLutTables*> cloudLuts(const lut::CloudLutSettings& settings, lut::CloudLutReport* report);

  vk::Context& context() { return *ctx_; }
  const vk::Context& context() const { return *ctx_; }
  // The blend path the cloud pass uses (after the first cloud render; Auto before).
  vk::PassTiming passTiming() const { return timer_.timing(); }
  clouds::BlendPath cloudBlendPath() const { return cloudPass_ ? cloudPass_->path() : clouds::BlendPath::Auto; }
  atmosphere::Atmosphere& atmosphere() { return *atmosphere_; }
  const BlobCache* cache() const { return cache_ ? &*cache_ : nullptr; }

  // The per-frame parameters of the sky passes for a request.
  static atmosphere::gpu::SkyFrameParams frameParams(const RenderRequest& request, const View& view);
  static atmosphere::gpu::SkyFrameParams frameParams(const RenderRequest& request) {
    return frameParams(request, perspectiveView(request));
  }
  // Camera-relative view-projection of the particle pass (Vulkan clip space: y down, depth 0..1).
  static glm::mat4 clipFromView(const View& view);
  static glm::mat4 clipFromView(const RenderRequest& request) { return clipFromView(perspectiveView(request)); }
  // The cloud field settings of a request.
  static Result<clouds::CloudSettings> cloudSettings(const RenderRequest& request);
  // The Monte Carlo reference of the request's clouds (clouds/reference.hpp) for its perspective
  // camera and sun: the frame's particles (none at coverage 0, the clear sky, as in a render).
  static Result<clouds::FieldReferenceImage> cloudReference(const RenderRequest& request, const clouds::FieldReferenceSettings& settings,
                                                            const std::function<void(int rowsDone)>& progress = {});

 private:
  Renderer() = default;
  // The cloud frame's host work (particles, occlusion, flat-layer coverage, shadow map) and its
  // upload; each phase is timed on `clock`.
  Status prepareClouds(const RenderRequest& request, const View& view, PhaseClock& phases);
  // The six faces of a cube map of `faceSize` pixels, in OpenEXR's strip.
  Result<RenderOutput> renderCubeStrip(const RenderRequest& request, int faceSize, const StepHook& hook);
  // Calls the step hook, keeping this render's state across whatever the hook renders.
  bool runHook(const StepHook& hook, int done, int total);
  std::unique_ptr<vk::Context> ctx_;
  std::unique_ptr<atmosphere::Atmosphere> atmosphere_;
  std::optional<BlobCache> cache_;
  std::optional<uint64_t> cloudLutKey_;
  std::optional<lut::CloudLutTextures> cloudTextures_;
  std::optional<uint64_t> cloudTexturesKey_;  // the tables the textures were made from
  std::unique_ptr<clouds::CloudPass> cloudPass_;
  // The cloud frame's host work depends on the camera's position, the sun, the atmosphere and the
  // clouds, not on where the camera looks: the six faces of a cube map share it (render() clears
  // it, so nothing outlives one request).
  struct HostClouds {
    uint64_t key = 0;
    std::vector<lut::gpu::CloudParticle> particles;  // occlusion applied
    clouds::CoverageGrid grid;
    clouds::SunShadowMap shadow;
    clouds::SunDepthMap sunDepth, sunDepthFar;
  };
  std::optional<HostClouds> hostClouds_;
  clouds::BlendPath cloudBlendPath_ = clouds::BlendPath::Auto;
  vk::Buffer readback_;  // host-visible copy of the last output image
  size_t particleCount_ = 0;

 public:
  size_t lastParticleCount() const { return particleCount_; }  // particles drawn by the last render
  std::optional<lut::CloudLutTables> cloudLuts_;
  vk::Image target_;
  vk::GpuTimer timer_;
};

// Header attributes written into every output file: renderer version and canonical request.
image::Attributes outputAttributes(const RenderRequest& request);

}  // namespace cumulus
