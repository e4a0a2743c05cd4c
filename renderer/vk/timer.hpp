#pragma once
// Device-time measurement of passes with timestamp queries.
#include <string>
#include <vector>

#include "vk/context.hpp"

namespace cumulus::vk {

struct PassTime {
  std::string name;
  double ms = 0.0;
};

class GpuTimer {
 public:
  static Result<GpuTimer> create(Context& ctx, uint32_t maxPasses = 32);
  GpuTimer() = default;
  GpuTimer(GpuTimer&&) noexcept = default;
  GpuTimer& operator=(GpuTimer&&) noexcept = default;

  // Call reset() in a command buffer before the first begin(); begin/end bracket one pass.
  void reset(VkCommandBuffer cmd);
  void begin(VkCommandBuffer cmd, const std::string& pass);
  void end(VkCommandBuffer cmd);
  // After the command buffer has completed: the device time of each pass, in recording order.
  Result<std::vector<PassTime>> results(Context& ctx) const;

 private:
  UniqueQueryPool pool_;
  uint32_t capacity_ = 0;
  std::vector<std::string> names_;
  double periodNs_ = 1.0;
  uint64_t validMask_ = ~0ull;
};

}  // namespace cumulus::vk
