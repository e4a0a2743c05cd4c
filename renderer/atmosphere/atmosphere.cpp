#include "atmosphere/atmosphere.hpp"

#include <chrono>
#include <cstring>

#include "common/log.hpp"

namespace cumulus::atmosphere {
namespace {

using vk::BindingDecl;
constexpr VkDescriptorType kImage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
constexpr VkDescriptorType kUniform = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;

// The bindings each pass's shader declares (shaders/atmosphere/*, numbers from
// shaders/shared/atmosphere_constants.h).
constexpr BindingDecl kTransmittanceBindings[] = {{ATMO_BINDING_PARAMS, kUniform}, {ATMO_BINDING_TRANSMITTANCE, kImage}};
constexpr BindingDecl kMultiscatterBindings[] = {
    {ATMO_BINDING_PARAMS, kUniform}, {ATMO_BINDING_TRANSMITTANCE, kImage}, {ATMO_BINDING_MULTISCATTER, kImage}};
constexpr BindingDecl kIrradianceBindings[] = {{ATMO_BINDING_PARAMS, kUniform},
                                               {ATMO_BINDING_TRANSMITTANCE, kImage},
                                               {ATMO_BINDING_MULTISCATTER, kImage},
                                               {ATMO_BINDING_IRRADIANCE, kImage}};
constexpr BindingDecl kSkyViewBindings[] = {{ATMO_BINDING_PARAMS, kUniform},
                                            {ATMO_BINDING_FRAME, kUniform},
                                            {ATMO_BINDING_TRANSMITTANCE, kImage},
                                            {ATMO_BINDING_MULTISCATTER, kImage},
                                            {ATMO_BINDING_IRRADIANCE, kImage},
                                            {ATMO_BINDING_SKYVIEW, kImage}};
constexpr BindingDecl kAerialBindings[] = {{ATMO_BINDING_PARAMS, kUniform},
                                           {ATMO_BINDING_FRAME, kUniform},
                                           {ATMO_BINDING_TRANSMITTANCE, kImage},
                                           {ATMO_BINDING_MULTISCATTER, kImage},
                                           {ATMO_BINDING_AERIAL_INSCATTER, kImage},
                                           {ATMO_BINDING_AERIAL_TRANSMITTANCE, kImage}};
constexpr BindingDecl kSkyBindings[] = {{ATMO_BINDING_PARAMS, kUniform},
                                        {ATMO_BINDING_FRAME, kUniform},
                                        {ATMO_BINDING_TRANSMITTANCE, kImage},
                                        {ATMO_BINDING_SKYVIEW, kImage}};

constexpr vk::Extent3 kLocal{ATMO_LOCAL_SIZE, ATMO_LOCAL_SIZE, 1};

void computeToAll(VkCommandBuffer cmd) {
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
              VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
}

}  // namespace

Result<std::unique_ptr<Atmosphere>> Atmosphere::create(vk::Context& ctx, const LutSizes& sizes) {
  std::unique_ptr<Atmosphere> a(new Atmosphere(ctx));
  if (auto s = a->init(sizes); !s) return s.error().withContext("creating the atmosphere");
  return a;
}

Status Atmosphere::init(const LutSizes& sizes) {
  sizes_ = sizes;
  auto& ctx = ctx_;
  const VkImageUsageFlags storage = VK_IMAGE_USAGE_STORAGE_BIT;
  CUMULUS_ASSIGN(paramsBuffer_, vk::Buffer::create(ctx, sizeof(gpu::AtmosphereParams), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                                    vk::Buffer::Memory::HostVisible));
  CUMULUS_ASSIGN(frameBuffer_, vk::Buffer::create(ctx, sizeof(gpu::SkyFrameParams), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                                   vk::Buffer::Memory::HostVisible));
  CUMULUS_ASSIGN(transmittance_, vk::Image::create(ctx, sizes.transmittance, kFormat, storage));
  CUMULUS_ASSIGN(multiscatter_, vk::Image::create(ctx, sizes.multiscatter, kFormat, storage));
  CUMULUS_ASSIGN(irradiance_, vk::Image::create(ctx, sizes.irradiance, kFormat, storage));
  CUMULUS_ASSIGN(skyView_, vk::Image::create(ctx, sizes.skyView, kFormat, storage));
  CUMULUS_ASSIGN(aerialInscatter_, vk::Image::create(ctx, sizes.aerial, kFormat, storage, true));
  CUMULUS_ASSIGN(aerialTransmittance_, vk::Image::create(ctx, sizes.aerial, kFormat, storage, true));

  CUMULUS_ASSIGN(transmittanceProgram_, vk::Program::compute(ctx, "atmosphere/transmittance.comp", kTransmittanceBindings, 0));
  CUMULUS_ASSIGN(multiscatterProgram_, vk::Program::compute(ctx, "atmosphere/multiscatter.comp", kMultiscatterBindings, 0));
  CUMULUS_ASSIGN(irradianceProgram_, vk::Program::compute(ctx, "atmosphere/irradiance.comp", kIrradianceBindings, 0));
  CUMULUS_ASSIGN(skyViewProgram_, vk::Program::compute(ctx, "atmosphere/skyview.comp", kSkyViewBindings, 0));
  CUMULUS_ASSIGN(aerialProgram_, vk::Program::compute(ctx, "atmosphere/aerial.comp", kAerialBindings, 0));
  CUMULUS_ASSIGN(skyProgram_, vk::Program::graphics(ctx, "atmosphere/sky.vert", "atmosphere/sky.frag", kSkyBindings, 0, kFormat));

  using vk::Bind;
  CUMULUS_ASSIGN(arena_, vk::DescriptorArena::create(ctx, 8));
  const Bind params = Bind::buffer_(ATMO_BINDING_PARAMS, paramsBuffer_);
  const Bind frame = Bind::buffer_(ATMO_BINDING_FRAME, frameBuffer_);
  const Bind t = Bind::storageImage(ATMO_BINDING_TRANSMITTANCE, transmittance_);
  const Bind ms = Bind::storageImage(ATMO_BINDING_MULTISCATTER, multiscatter_);
  const Bind irr = Bind::storageImage(ATMO_BINDING_IRRADIANCE, irradiance_);
  const Bind sv = Bind::storageImage(ATMO_BINDING_SKYVIEW, skyView_);
  const Bind api = Bind::storageImage(ATMO_BINDING_AERIAL_INSCATTER, aerialInscatter_);
  const Bind apt = Bind::storageImage(ATMO_BINDING_AERIAL_TRANSMITTANCE, aerialTransmittance_);
  CUMULUS_ASSIGN(transmittanceSet_, arena_.set(ctx, transmittanceProgram_, std::initializer_list<Bind>{params, t}));
  CUMULUS_ASSIGN(multiscatterSet_, arena_.set(ctx, multiscatterProgram_, std::initializer_list<Bind>{params, t, ms}));
  CUMULUS_ASSIGN(irradianceSet_, arena_.set(ctx, irradianceProgram_, std::initializer_list<Bind>{params, t, ms, irr}));
  CUMULUS_ASSIGN(skyViewSet_, arena_.set(ctx, skyViewProgram_, std::initializer_list<Bind>{params, frame, t, ms, irr, sv}));
  CUMULUS_ASSIGN(aerialSet_, arena_.set(ctx, aerialProgram_, std::initializer_list<Bind>{params, frame, t, ms, api, apt}));
  CUMULUS_ASSIGN(skySet_, arena_.set(ctx, skyProgram_, std::initializer_list<Bind>{params, frame, t, sv}));
  return {};
}

Result<PrecomputeReport> Atmosphere::prepare(const gpu::AtmosphereParams& params, const BlobCache* cache) {
  const auto start = std::chrono::steady_clock::now();
  PrecomputeReport report;
  const uint64_t key = precomputedKey(params, sizes_);
  if (currentKey_ && *currentKey_ == key) return report;
  params_ = params;
  std::memcpy(paramsBuffer_.mapped(), &params_, sizeof params_);
  currentKey_.reset();
  constexpr const char* kName = "atmosphere";
  if (cache) {
    auto blob = cache->load(kName, key);
    if (blob) {
      if (auto s = deserialize(*blob); s) {
        report.loadedFromCache = true;
        currentKey_ = key;
      } else {
        report.cacheWarning = s.error().message;
      }
    } else if (blob.error().kind != ErrorKind::NotFound) {
      report.cacheWarning = blob.error().message;
    }
    if (!report.cacheWarning.empty()) log::warn(report.cacheWarning + "; recomputing");
  }
  if (!currentKey_) {
    CUMULUS_TRY(compute(report));
    report.computed = true;
    currentKey_ = key;
    if (cache) {
      CUMULUS_ASSIGN(auto bytes, serialize());
      if (auto s = cache->store(kName, key, bytes.data(), bytes.size()); !s)
        log::warn("cannot store the atmosphere tables in the cache: " + s.error().message);
    }
  }
  report.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return report;
}

Status Atmosphere::compute(PrecomputeReport& report) {
  CUMULUS_ASSIGN(vk::GpuTimer timer, vk::GpuTimer::create(ctx_, 4));
  CUMULUS_TRY(ctx_.submitAndWait([&](VkCommandBuffer cmd) {
    timer.reset(cmd);
    timer.pass(cmd, "atmosphere.transmittance", [&](VkCommandBuffer c) {
      vk::dispatch(c, transmittanceProgram_, transmittanceSet_, nullptr, 0, sizes_.transmittance, kLocal);
    });
    computeToAll(cmd);
    timer.pass(cmd, "atmosphere.multiscatter", [&](VkCommandBuffer c) {
      vk::dispatch(c, multiscatterProgram_, multiscatterSet_, nullptr, 0, sizes_.multiscatter, kLocal);
    });
    computeToAll(cmd);
    timer.pass(cmd, "atmosphere.irradiance", [&](VkCommandBuffer c) {
      vk::dispatch(c, irradianceProgram_, irradianceSet_, nullptr, 0, sizes_.irradiance, kLocal);
    });
    computeToAll(cmd);
  }));
  CUMULUS_ASSIGN(report.passes, timer.results(ctx_));
  return {};
}

Result<std::vector<uint8_t>> Atmosphere::serialize() {
  std::vector<uint8_t> out;
  for (const vk::Image* img : {&transmittance_, &multiscatter_, &irradiance_}) {
    CUMULUS_ASSIGN(auto bytes, img->readback(ctx_));
    out.insert(out.end(), bytes.begin(), bytes.end());
  }
  return out;
}

Status Atmosphere::deserialize(const std::vector<uint8_t>& bytes) {
  size_t expected = 0;
  for (const vk::Image* img : {&transmittance_, &multiscatter_, &irradiance_})
    expected += img->extent().texels() * img->bytesPerTexel();
  if (bytes.size() != expected)
    return makeError(ErrorKind::Corrupt, "cached atmosphere tables have " + std::to_string(bytes.size()) +
                                             " bytes, expected " + std::to_string(expected));
  size_t offset = 0;
  for (vk::Image* img : {&transmittance_, &multiscatter_, &irradiance_}) {
    const size_t n = img->extent().texels() * img->bytesPerTexel();
    CUMULUS_TRY(img->upload(ctx_, bytes.data() + offset, n));
    offset += n;
  }
  return {};
}

void Atmosphere::setFrame(const gpu::SkyFrameParams& frame) {
  std::memcpy(frameBuffer_.mapped(), &frame, sizeof frame);
}

void Atmosphere::recordSkyView(VkCommandBuffer cmd, vk::GpuTimer* timer) {
  vk::timedPass(timer, cmd, "atmosphere.skyview", [&](VkCommandBuffer c) {
    vk::dispatch(c, skyViewProgram_, skyViewSet_, nullptr, 0, sizes_.skyView, kLocal);
  });
  computeToAll(cmd);
}

void Atmosphere::recordAerial(VkCommandBuffer cmd, vk::GpuTimer* timer) {
  vk::timedPass(timer, cmd, "atmosphere.aerial", [&](VkCommandBuffer c) {
    vk::dispatch(c, aerialProgram_, aerialSet_, nullptr, 0, {sizes_.aerial.width, sizes_.aerial.height, 1}, kLocal);
  });
  computeToAll(cmd);
}

void Atmosphere::recordSky(VkCommandBuffer cmd, const vk::Image& target, vk::GpuTimer* timer) {
  vk::timedPass(timer, cmd, "atmosphere.sky", [&](VkCommandBuffer c) {
    // Earlier reads or writes of the target (a previous frame, a readback) finish first.
    vk::barrier(c, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
    // Every pixel is written.
    vk::beginColorRendering(c, target, VK_ATTACHMENT_LOAD_OP_DONT_CARE);
    vkCmdBindPipeline(c, VK_PIPELINE_BIND_POINT_GRAPHICS, skyProgram_.pipeline());
    vkCmdBindDescriptorSets(c, VK_PIPELINE_BIND_POINT_GRAPHICS, skyProgram_.layout(), 0, 1, &skySet_, 0, nullptr);
    vkCmdDraw(c, 3, 1, 0, 0);
    vkCmdEndRendering(c);
  });
  vk::barrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
              VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
}

}  // namespace cumulus::atmosphere
