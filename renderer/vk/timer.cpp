#include "vk/timer.hpp"

namespace cumulus::vk {

Result<GpuTimer> GpuTimer::create(Context& ctx, uint32_t maxPasses) {
  GpuTimer t;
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
  vkCmdResetQueryPool(cmd, pool_.get(), 0, capacity_ * 2);
  names_.clear();
}

void GpuTimer::begin(VkCommandBuffer cmd, const std::string& pass) {
  if (names_.size() >= capacity_) return;  // more passes than slots: the extra ones go untimed
  names_.push_back(pass);
  vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool_.get(), uint32_t(names_.size() - 1) * 2);
}

void GpuTimer::end(VkCommandBuffer cmd) {
  if (names_.empty() || names_.size() > capacity_) return;
  vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool_.get(), uint32_t(names_.size() - 1) * 2 + 1);
}

Result<std::vector<PassTime>> GpuTimer::results(Context& ctx) const {
  std::vector<PassTime> out;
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
