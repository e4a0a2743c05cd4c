#include "core/renderer.hpp"

#include <chrono>
#include <cstring>

#include "common/geometry.hpp"
#include "core/version.hpp"

namespace cumulus {

Result<std::unique_ptr<Renderer>> Renderer::create(const RendererOptions& options) {
  std::unique_ptr<Renderer> r(new Renderer());
  CUMULUS_ASSIGN(r->ctx_, vk::Context::create(options.vulkan));
  CUMULUS_ASSIGN(r->atmosphere_, atmosphere::Atmosphere::create(*r->ctx_, options.lutSizes));
  CUMULUS_ASSIGN(r->timer_, vk::GpuTimer::create(*r->ctx_, 16));
  if (options.useCache) r->cache_.emplace(BlobCache::resolveDir(options.cacheDir));
  return r;
}

Result<atmosphere::PrecomputeReport> Renderer::precompute(const atmosphere::AtmosphereSettings& settings) {
  return atmosphere_->prepare(atmosphere::toGpu(settings), cache());
}

Result<const lut::CloudLutTables*> Renderer::cloudLuts(lut::CloudLutReport* report) {
  return cloudLuts(lut::CloudLutSettings{}, report);
}

Result<const lut::CloudLutTables*> Renderer::cloudLuts(const lut::CloudLutSettings& settings, lut::CloudLutReport* report) {
  const uint64_t key = lut::cloudLutKey(settings);
  if (!cloudLuts_ || cloudLutKey_ != key) {
    CUMULUS_ASSIGN(auto tables, lut::loadOrComputeCloudLuts(settings, cache(), report));
    cloudLuts_ = std::move(tables);
    cloudLutKey_ = key;
  } else if (report) {
    *report = {};
  }
  return &*cloudLuts_;
}

atmosphere::gpu::SkyFrameParams Renderer::frameParams(const RenderRequest& request) {
  const auto& cam = request.camera;
  const CameraBasis basis = cameraBasis(cam.heading_deg, cam.pitch_deg, cam.roll_deg);
  const glm::dvec3 sun = directionFromAzimuthElevation(request.sun.azimuth_deg, request.sun.elevation_deg);
  const double tanHalfV = std::tan(radians(cam.vfov_deg) * 0.5);
  const double aspect = double(request.output.width) / double(request.output.height);
  atmosphere::gpu::SkyFrameParams f{};
  f.cameraPosition_m = glm::vec4(glm::vec3(cam.position_m), 1.0f);
  f.cameraForward = glm::vec4(glm::vec3(basis.forward), 0.0f);
  f.cameraRight = glm::vec4(glm::vec3(basis.right), 0.0f);
  f.cameraUp = glm::vec4(glm::vec3(basis.up), 0.0f);
  f.sunDirection = glm::vec4(glm::vec3(sun), 0.0f);
  f.projection = glm::vec4(float(tanHalfV * aspect), float(tanHalfV), float(request.output.width),
                           float(request.output.height));
  f.aerial = glm::vec4(32000.0f, 0.0f, 0.0f, 0.0f);  // 32 km of aerial perspective, 1 km per slice
  return f;
}

Result<RenderOutput> Renderer::render(const RenderRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  RenderOutput out;
  CUMULUS_ASSIGN(out.precompute, atmosphere_->prepare(atmosphere::toGpu(request.atmosphere), cache()));
  const vk::Extent3 size{uint32_t(request.output.width), uint32_t(request.output.height), 1};
  if (!target_.get() || target_.extent().width != size.width || target_.extent().height != size.height) {
    target_ = vk::Image();
    CUMULUS_ASSIGN(target_, vk::Image::create(*ctx_, size, atmosphere::Atmosphere::kFormat,
                                              VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT));
  }
  atmosphere_->setFrame(frameParams(request));
  CUMULUS_TRY(ctx_->submitAndWait([&](VkCommandBuffer cmd) {
    timer_.reset(cmd);
    atmosphere_->recordSkyView(cmd, &timer_);
    atmosphere_->recordSky(cmd, target_, &timer_);
  }));
  CUMULUS_ASSIGN(out.passes, timer_.results(*ctx_));
  CUMULUS_ASSIGN(auto bytes, target_.readback(*ctx_));
  out.image = image::FloatImage(int(size.width), int(size.height));
  std::memcpy(out.image.rgba.data(), bytes.data(), std::min(bytes.size(), out.image.rgba.size() * sizeof(float)));
  out.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

image::Attributes outputAttributes(const RenderRequest& request) {
  return {{"cumulus:renderer", kRendererName}, {"cumulus:request", canonicalJson(request).dump()}};
}

}  // namespace cumulus
