#include "core/renderer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "common/geometry.hpp"
#include "common/hash.hpp"
#include "core/environment.hpp"
#include "core/version.hpp"

#include <glm/gtc/matrix_transform.hpp>

namespace cumulus {

Result<std::unique_ptr<Renderer>> Renderer::create(const RendererOptions& options) {
  std::unique_ptr<Renderer> r(new Renderer());
  CUMULUS_ASSIGN(r->ctx_, vk::Context::create(options.vulkan));
  CUMULUS_ASSIGN(r->atmosphere_, atmosphere::Atmosphere::create(*r->ctx_, options.lutSizes));
  const vk::PassTiming timing = options.passTiming.value_or(
      r->ctx_->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? vk::PassTiming::Serial : vk::PassTiming::Timestamps);
  CUMULUS_ASSIGN(r->timer_, vk::GpuTimer::create(*r->ctx_, 16, timing));
  if (options.useCache) r->cache_.emplace(BlobCache::resolveDir(options.cacheDir));
  r->cloudBlendPath_ = options.cloudBlendPath;
  if (const char* e = std::getenv("CUMULUS_CLOUD_PATH"); e && *e && r->cloudBlendPath_ == clouds::BlendPath::Auto) {
    auto p = clouds::parseBlendPath(e);
    if (!p) return p.error().withContext("CUMULUS_CLOUD_PATH");
    r->cloudBlendPath_ = *p;
  }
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

View Renderer::perspectiveView(const RenderRequest& request) {
  const auto& cam = request.camera;
  View v;
  v.basis = cameraBasis(cam.heading_deg, cam.pitch_deg, cam.roll_deg);
  v.tanHalfY = std::tan(radians(cam.vfov_deg) * 0.5);
  v.tanHalfX = v.tanHalfY * double(request.output.width) / double(request.output.height);
  v.width = request.output.width;
  v.height = request.output.height;
  return v;
}

atmosphere::gpu::SkyFrameParams Renderer::frameParams(const RenderRequest& request, const View& view) {
  const auto& cam = request.camera;
  const CameraBasis& basis = view.basis;
  const glm::dvec3 sun = directionFromAzimuthElevation(request.sun.azimuth_deg, request.sun.elevation_deg);
  atmosphere::gpu::SkyFrameParams f{};
  f.cameraPosition_m = glm::vec4(glm::vec3(cam.position_m), 1.0f);
  f.cameraForward = glm::vec4(glm::vec3(basis.forward), 0.0f);
  f.cameraRight = glm::vec4(glm::vec3(basis.right), 0.0f);
  f.cameraUp = glm::vec4(glm::vec3(basis.up), 0.0f);
  f.sunDirection = glm::vec4(glm::vec3(sun), 0.0f);
  f.projection = glm::vec4(float(view.tanHalfX), float(view.tanHalfY), float(view.width), float(view.height));
  f.aerial = glm::vec4(32000.0f, 0.0f, 0.0f, 0.0f);  // 32 km of aerial perspective, 1 km per slice
  return f;
}

Result<clouds::FieldReferenceImage> Renderer::cloudReference(const RenderRequest& request, const clouds::FieldReferenceSettings& settings,
                                                             const std::function<void(int rowsDone)>& progress) {
  if (request.camera.kind != "perspective")
    return makeError(ErrorKind::InvalidArgument,
                     "camera.kind: the reference renders perspective cameras only, got '" + request.camera.kind + "'");
  CUMULUS_ASSIGN(const clouds::CloudSettings cs, cloudSettings(request));
  // The field would still spawn faint particles at coverage 0.
  const auto particles =
      request.clouds.coverage > 0.0 ? clouds::buildParticles(cs, request.camera.position_m) : std::vector<lut::gpu::CloudParticle>{};
  const View view = perspectiveView(request);
  clouds::FieldReferenceView rv;
  rv.forward = view.basis.forward;
  rv.right = view.basis.right;
  rv.up = view.basis.up;
  rv.tanHalfX = view.tanHalfX;
  rv.tanHalfY = view.tanHalfY;
  rv.width = view.width;
  rv.height = view.height;
  return clouds::renderFieldReference(particles, directionFromAzimuthElevation(request.sun.azimuth_deg, request.sun.elevation_deg), rv,
                                      settings, progress);
}

Result<clouds::CloudSettings> Renderer::cloudSettings(const RenderRequest& r) {
  clouds::CloudSettings c;
  c.coverage = r.clouds.coverage;
  c.density = r.clouds.density;
  c.baseAltitude_m = r.clouds.base_altitude_m;
  c.thickness_m = r.clouds.thickness_m;
  c.wind_mps = r.clouds.wind_mps;
  c.time_s = r.clouds.time_s;
  c.seed = uint64_t(r.clouds.seed);
  CUMULUS_ASSIGN(c.quality, clouds::qualityPreset(r.clouds.quality));
  if (r.clouds.resolution == "full") c.quality.downscale = 1;
  else if (r.clouds.resolution == "half") c.quality.downscale = 2;
  else if (r.clouds.resolution == "quarter") c.quality.downscale = 4;
  c.planetRadius_m = r.atmosphere.planetRadius_m;
  if (!r.clouds.weather_map_png_base64.empty()) {
    auto m = clouds::decodeWeatherMap(r.clouds.weather_map_png_base64, r.clouds.weather_map_extent_m);
    if (!m) return m.error().withContext("clouds.weather_map_png_base64");
    c.weatherMap = std::move(m).value();
  }
  return c;
}

// Of the in-scatter in the clouds' shadow, the share the shafts remove: the aerial volume's
// in-scatter also holds multiply scattered light, which still reaches shadowed air
// (heuristic; single scattering is most of it over the few kilometres under a cloud).
constexpr double kShaftStrength = 0.8;

// Depth only clips.
glm::mat4 Renderer::clipFromView(const View& v) {
  const glm::dmat4 view = glm::lookAtRH(glm::dvec3(0.0), v.basis.forward, v.basis.up);
  glm::dmat4 proj = glm::perspectiveRH_ZO(2.0 * std::atan(v.tanHalfY), v.tanHalfX / v.tanHalfY, 1.0, 1e6);
  proj[1][1] *= -1.0;
  return glm::mat4(proj * view);
}

// Host-side phases of a render, timed as consecutive laps ("cpu.*"), listed after the device passes.
struct PhaseClock {
  std::vector<vk::PassTime> phases;
  std::chrono::steady_clock::time_point lapStart = std::chrono::steady_clock::now();
  void restart() { lapStart = std::chrono::steady_clock::now(); }
  void lap(const char* name) {
    const auto now = std::chrono::steady_clock::now();
    phases.push_back({name, std::chrono::duration<double, std::milli>(now - lapStart).count()});
    lapStart = now;
  }
};

Status Renderer::prepareClouds(const RenderRequest& request, const View& view, PhaseClock& phases) {
  CUMULUS_ASSIGN(const clouds::CloudSettings cs, cloudSettings(request));
  CUMULUS_ASSIGN(const lut::CloudLutTables* tables, cloudLuts(nullptr));
  // Re-upload when the tables in memory are not those the textures hold (cloudLuts() with other
  // settings, e.g. by `cumulus particle`, replaces them).
  if (!cloudTextures_ || cloudTexturesKey_ != cloudLutKey_) {
    cloudTextures_.reset();
    CUMULUS_ASSIGN(auto tex, lut::CloudLutTextures::create(*ctx_, *tables));
    cloudTextures_ = std::move(tex);
    cloudTexturesKey_ = cloudLutKey_;
  }
  if (!cloudPass_) {
    CUMULUS_ASSIGN(cloudPass_, clouds::CloudPass::create(*ctx_, cloudBlendPath_));
  }
  phases.restart();
  const glm::dvec3 toSun = directionFromAzimuthElevation(request.sun.azimuth_deg, request.sun.elevation_deg);
  const double cut = cs.quality.cutoffDistance_m;
  const bool shafts = request.clouds.light_shafts;
  const auto canonical = canonicalJson(request);
  const uint64_t key = Hasher()
                           .str(canonical["camera"]["position_m"].dump())
                           .str(canonical["sun"].dump())
                           .str(canonical["atmosphere"].dump())
                           .str(canonical["clouds"].dump())
                           .value();
  if (!hostClouds_ || hostClouds_->key != key) {
    hostClouds_.reset();
    HostClouds h;
    h.key = key;
    h.particles = clouds::buildParticles(cs, request.camera.position_m);
    phases.lap("cpu.particles");
    // Tiles of twice the inner cell: the result does not depend on their size
    // (LightOcclusion.TheTileSizeChangesNothing), and the outer rings' kilometre-wide particles
    // sit in 4 x fewer tile lists than at the inner cell's size (cpu.occlusion ~20-35 % less).
    clouds::computeLightOcclusion(h.particles, toSun, 2.0 * cs.quality.innerCellSize_m);
    phases.lap("cpu.occlusion");
    // The flat layer's coverage: a world-aligned grid reaching 4 cut-offs from the camera.
    const int gridSize = 96;  // 3.3 km texels at normal quality, prefiltered: the haze hides more
    h.grid = clouds::coverageGrid(cs, request.camera.position_m, gridSize, 8.0 * cut / gridSize);
    phases.lap("cpu.flat_coverage");
    // Light shafts: the clouds' shadow over 32 km around the camera (the aerial-perspective
    // range the shafts are marched over), 125 m per texel. Off: a 1-texel map, no CPU cost; the
    // shafts pass then stores nothing.
    h.shadow = clouds::computeSunShadowMap(shafts ? h.particles : std::vector<lut::gpu::CloudParticle>{}, toSun,
                                           request.camera.position_m, shafts ? 256 : 1, 125.0);
    phases.lap("cpu.shadow_map");
    // The direct sunlight across each particle: the sun depth maps around the camera, on the
    // shadow map's axes, the near one and the coarser one out to the cut-off. Beyond them the
    // particles keep their per-particle occlusion.
    const glm::dvec3 cam = request.camera.position_m;
    h.sunDepth = clouds::computeSunDepthMap(h.particles, toSun, cam, clouds::kSunDepthTexels, clouds::kSunDepthTexel_m);
    h.sunDepthFar = clouds::computeSunDepthMap(h.particles, toSun, cam, clouds::kSunDepthTexels, clouds::farSunDepthTexel_m(cs.quality));
    phases.lap("cpu.sun_depth");
    hostClouds_ = std::move(h);
  }
  const auto& particles = hostClouds_->particles;
  const auto& grid = hostClouds_->grid;
  const auto& shadow = hostClouds_->shadow;
  const auto& sunDepth = hostClouds_->sunDepth;
  const auto& sunDepthFar = hostClouds_->sunDepthFar;
  particleCount_ = particles.size();
  lut::gpu::CloudFrameParams cf{};
  const glm::mat4 m = clipFromView(view);
  cf.clipFromView0 = m[0];
  cf.clipFromView1 = m[1];
  cf.clipFromView2 = m[2];
  cf.clipFromView3 = m[3];
  cf.toSun = glm::vec4(glm::vec3(toSun), 0.9f);
  // A particle-pass pixel's angle at the image centre (the outline's anti-aliasing width).
  const double pixelAngle = 2.0 * view.tanHalfY / view.height * cs.quality.downscale;
  cf.lut = glm::vec4(float(tables->scattering.minOpticalRadius), 1.0f, 0.0f, float(pixelAngle));
  cf.scatSize = glm::vec4(tables->scattering.size);
  cf.odSize = glm::vec4(tables->opticalDepth.size);
  // The flat layer: from 80 % of the particle cut-off (where the particles start fading) out
  // to the horizon.
  cf.flatLayer = glm::vec4(float(cs.baseAltitude_m + 0.5 * cs.thickness_m), float(clouds::flatLayerOpticalThickness(cs)), 1.0f,
                           float(clouds::kFlatFill));
  cf.flatFade = glm::vec4(float(0.8 * cut), float(cut), float(grid.mean), 0.0f);
  cf.coverageMap = glm::vec4(float(grid.origin_m.x), float(grid.origin_m.y), float(grid.texel_m), float(grid.size));
  cf.shadowAxisU = glm::vec4(glm::vec3(shadow.axisU), float(shadow.origin_m.x));
  cf.shadowAxisV = glm::vec4(glm::vec3(shadow.axisV), float(shadow.origin_m.y));
  cf.shafts = glm::vec4(float(shadow.texel_m), float(shadow.size), shafts ? 1.0f : 0.0f, float(kShaftStrength));
  cf.diffusion = glm::vec4(float(clouds::kDiffusionAsymmetry), float(clouds::kMeanChordDensity), 0.0f, 0.0f);
  cf.sunDepth = glm::vec4(float(sunDepth.origin_m.x), float(sunDepth.origin_m.y), float(sunDepth.texel_m), float(sunDepth.size));
  cf.sunDepthFar =
      glm::vec4(float(sunDepthFar.origin_m.x), float(sunDepthFar.origin_m.y), float(sunDepthFar.texel_m), float(sunDepthFar.size));
  const auto blending = request.clouds.blending == "alpha" ? clouds::Blending::Alpha : clouds::Blending::Volume;
  const vk::Extent3 size{uint32_t(view.width), uint32_t(view.height), 1};
  CUMULUS_TRY(cloudPass_->upload(particles, cf, size, cs.quality.downscale, blending, &grid, &shadow, &sunDepth, &sunDepthFar));
  phases.lap("cpu.upload");
  return {};
}

int Renderer::renderSteps(const RenderRequest& request) {
  return request.camera.kind == "perspective" ? 1 : env::kFaceCount;
}

namespace {
// Adds a step's timings to the render's: device passes and host phases summed by name, in the
// order they first appear.
void accumulate(RenderOutput& total, const RenderOutput& step) {
  for (const auto& p : step.passes) {
    auto it = std::find_if(total.passes.begin(), total.passes.end(), [&](const vk::PassTime& t) { return t.name == p.name; });
    if (it == total.passes.end()) total.passes.push_back(p);
    else it->ms += p.ms;
  }
  if (step.precompute.computed || step.precompute.loadedFromCache) total.precompute = step.precompute;
}
}  // namespace

bool Renderer::runHook(const StepHook& hook, int done, int total) {
  // What the hook renders must not displace this render's state: its faces' shared cloud work
  // and the particle count its caller reads.
  std::optional<HostClouds> mine = std::move(hostClouds_);
  const size_t particles = particleCount_;
  const bool go = hook(done, total);
  hostClouds_ = std::move(mine);
  particleCount_ = particles;
  return go;
}

Result<RenderOutput> Renderer::renderCubeStrip(const RenderRequest& request, int faceSize, const StepHook& hook) {
  RenderOutput out;
  out.image = image::FloatImage(faceSize, env::kFaceCount * faceSize);
  const glm::dmat3 worldFromEnv = env::worldFromEnv(request.camera.heading_deg);
  // A face's pixel centres run from one cube edge to the other (OpenEXR's layout): pixel j looks
  // at tan = 2 j / (N - 1) - 1. Each face is rendered with a guard band of kGuard pixels on every
  // side, then cropped, so its border pixels are interior to the frame: the clouds (drawn at
  // reduced resolution) and the light shafts (1/4) are upsampled from both sides of a cube edge,
  // not extrapolated at the frame's edge, and adjacent faces agree there.
  constexpr int kGuard = 8;
  const int rendered = faceSize + 2 * kGuard;
  const double tanHalf = faceSize > 1 ? double(rendered) / double(faceSize - 1) : 1.0;
  for (int f = 0; f < env::kFaceCount; ++f) {
    const env::FaceFrame frame = env::faceFrame(env::Face(f));
    View view;
    view.basis = {worldFromEnv * frame.forward, worldFromEnv * frame.right, worldFromEnv * frame.up};
    view.tanHalfX = view.tanHalfY = tanHalf;
    view.width = view.height = rendered;
    auto face = renderView(request, view);
    if (!face) return face.error().withContext(std::string("cube face ") + env::toString(env::Face(f)));
    for (int row = 0; row < faceSize; ++row) {
      const float* src = face->image.pixel(kGuard, kGuard + row);
      std::copy(src, src + size_t(faceSize) * 4, out.image.pixel(0, f * faceSize + row));
    }
    accumulate(out, *face);
    if (hook && !runHook(hook, f + 1, env::kFaceCount) && f + 1 < env::kFaceCount)
      return makeError(ErrorKind::Cancelled, "cancelled after " + std::to_string(f + 1) + " of 6 cube faces");
  }
  return out;
}

Result<RenderOutput> Renderer::render(const RenderRequest& request, const StepHook& hook) {
  const auto start = std::chrono::steady_clock::now();
  Result<RenderOutput> out = makeError(ErrorKind::Internal, "no render");
  // The host cloud work is shared by the faces of one render only: a repeated frame (a
  // benchmark, a sequence) pays for it every time, as a new request would.
  hostClouds_.reset();
  if (request.camera.kind == "cubemap") {
    out = renderCubeStrip(request, request.output.width, hook);
  } else if (request.camera.kind == "equirect") {
    out = renderCubeStrip(request, env::panoramaFaceSize(request.output.width), hook);
    if (out) {
      const auto resampleStart = std::chrono::steady_clock::now();
      out->image = env::resampleLatLong(out->image, request.output.width, request.output.height);
      out->passes.push_back({"cpu.resample", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                                                        resampleStart).count()});
    }
  } else {
    out = renderView(request, perspectiveView(request));
    if (out && hook) runHook(hook, 1, 1);
  }
  if (out) out->wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

Result<RenderOutput> Renderer::renderView(const RenderRequest& request, const View& view) {
  const auto start = std::chrono::steady_clock::now();
  RenderOutput out;
  CUMULUS_ASSIGN(out.precompute, atmosphere_->prepare(atmosphere::toGpu(request.atmosphere), cache()));
  const vk::Extent3 size{uint32_t(view.width), uint32_t(view.height), 1};
  // One output image: the sky pass draws into it (clear sky), or the cloud composite writes it.
  if (!target_.get() || target_.extent().width != size.width || target_.extent().height != size.height) {
    target_ = vk::Image();
    CUMULUS_ASSIGN(target_, vk::Image::create(*ctx_, size, atmosphere::Atmosphere::kFormat,
                                              VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT));
  }
  const VkDeviceSize imageBytes = VkDeviceSize(size.width) * size.height * 4 * sizeof(float);
  if (!readback_.get() || readback_.size() < imageBytes) {
    readback_ = vk::Buffer();
    CUMULUS_ASSIGN(readback_, vk::Buffer::create(*ctx_, imageBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, vk::Buffer::Memory::HostVisible));
  }
  atmosphere_->setFrame(frameParams(request, view));
  const bool withClouds = request.clouds.coverage > 0.0;
  particleCount_ = 0;
  PhaseClock phases;
  if (withClouds) CUMULUS_TRY(prepareClouds(request, view, phases));
  Status recorded;
  phases.restart();
  CUMULUS_TRY(ctx_->submitAndWait([&](VkCommandBuffer cmd) {
    timer_.reset(cmd);
    atmosphere_->recordSkyView(cmd, &timer_);
    if (withClouds) atmosphere_->recordAerial(cmd, &timer_);
    // A cloud frame computes the sky in its composite; the sky pass draws the clear sky.
    if (withClouds) recorded = cloudPass_->record(cmd, *cloudTextures_, *atmosphere_, target_, &timer_);
    else atmosphere_->recordSky(cmd, target_, &timer_);
    // The readback copy rides in the same submission, into a buffer kept between renders.
    target_.recordCopyTo(cmd, readback_);
  }));
  CUMULUS_TRY(recorded);
  phases.lap("wall.device");  // submission to completion: the device passes above, as the host saw them
  CUMULUS_ASSIGN(out.passes, timer_.results(*ctx_));
  // Copied straight from the mapped buffer: a zero-filled image overwritten after would touch
  // every page twice.
  const float* texels = static_cast<const float*>(readback_.mapped());
  out.image.width = int(size.width);
  out.image.height = int(size.height);
  out.image.rgba.assign(texels, texels + size_t(size.width) * size.height * 4);
  phases.lap("cpu.readback");
  out.passes.insert(out.passes.end(), phases.phases.begin(), phases.phases.end());
  out.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

image::Attributes outputAttributes(const RenderRequest& request) {
  return {{"cumulus:renderer", kRendererName}, {"cumulus:request", canonicalJson(request).dump()}};
}

}  // namespace cumulus
