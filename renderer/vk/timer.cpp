#include "vk/timer.hpp"

#include <chrono>

#include "vk/resources.hpp"

namespace cumulus::vk {

const char* toString(PassTiming timing) { return timing == PassTiming::Serial ? "serial" : "timestamps"; }

Result<PassTiming> parsePassTiming(const std::string& name) {
  if (name == "timestamps") return PassTiming::Timestamps;
  if (name == "serial") return PassTiming::Serial;
  return makeError(ErrorKind::InvalidArgument, "unknown pass timing '" + name + "' (timestamps, serial)");
}

Result<GpuTimer> GpuTimer::create(Context& ctx, uint32_t maxPasses, PassTiming timing) {
  GpuTimer t;
  t.timing_ = timing;
  t.ctx_ = &ctx;
  t.capacity_ = maxPasses;
  VkQueryPoolCreateInfo ci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  ci.queryType = VK_QUERY_TYPE_TIMESTAMP;
  ci.queryCount = maxPasses * 2;
  VkQueryPool pool;
  VK_TRY(vkCreateQueryPool(ctx.device(), &ci, nullptr, &pool), "vkCreateQueryPool");
  t.pool_ = UniqueQueryPool(ctx.device(), pool);
  t.periodNs_ = ctx.properties().limits.timestampPeriod;
  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(ctx.physicalDevice(), &nq, nullptr);
  std::vector<VkQueueFamilyProperties> families(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(ctx.physicalDevice(), &nq, families.data());
  const uint32_t bits = families[ctx.queueFamily()].timestampValidBits;
  t.validMask_ = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
  return t;
}

void GpuTimer::reset(VkCommandBuffer cmd) {
  names_.clear();
  serialMs_.clear();
  serialStatus_ = {};
  if (timing_ == PassTiming::Timestamps) vkCmdResetQueryPool(cmd, pool_.get(), 0, capacity_ * 2);
}

void GpuTimer::pass(VkCommandBuffer cmd, const std::string& name, const std::function<void(VkCommandBuffer)>& body) {
  if (timing_ == PassTiming::Serial) {
    // After a failed submission nothing more is run: the frame fails with its error.
    if (!serialStatus_.ok()) return;
    const auto start = std::chrono::steady_clock::now();
    serialStatus_ = ctx_->submitAndWait([&](VkCommandBuffer own) {
      // Its first scope is every command submitted before, in earlier submissions too.
      barrier(own, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT,
              VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
      body(own);
    });
    names_.push_back(name);
    serialMs_.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    return;
  }
  // More passes than slots: the extra ones go untimed.
  const bool timed = names_.size() < capacity_;
  if (timed) {
    names_.push_back(name);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool_.get(), uint32_t(names_.size() - 1) * 2);
  }
  body(cmd);
  if (timed) vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool_.get(), uint32_t(names_.size() - 1) * 2 + 1);
}

Result<std::vector<PassTime>> GpuTimer::results(Context& ctx) const {
  std::vector<PassTime> out;
  if (timing_ == PassTiming::Serial) {
    if (!serialStatus_.ok()) return serialStatus_.error();
    for (size_t i = 0; i < names_.size(); ++i) out.push_back({names_[i], serialMs_[i]});
    return out;
  }
  if (names_.empty()) return out;
  std::vector<uint64_t> stamps(names_.size() * 2);
  VK_TRY(vkGetQueryPoolResults(ctx.device(), pool_.get(), 0, uint32_t(stamps.size()), stamps.size() * sizeof(uint64_t),
                               stamps.data(), sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
         "vkGetQueryPoolResults");
  for (size_t i = 0; i < names_.size(); ++i) {
    const uint64_t dt = (stamps[2 * i + 1] - stamps[2 * i]) & validMask_;
    out.push_back({names_[i], double(dt) * periodNs_ * 1e-6});
  }
  return out;
}

}  // namespace cumulus::vk
