#pragma once
// Device-time measurement of passes: timestamp queries inside the frame's command buffer, or
// (serial) each pass submitted on its own and timed by the host from submission to completion.
#include <functional>
#include <string>
#include <vector>

#include "vk/context.hpp"

namespace cumulus::vk {

struct PassTime {
  std::string name;
  double ms = 0.0;
};

enum class PassTiming {
  Timestamps,  // vkCmdWriteTimestamp2 around each pass; no cost to the frame
  // Each pass in a submission of its own, timed from submission to completion: lavapipe ends a
  // timestamp query when its next draw runs, so compute passes' times land in later passes;
  // this mode gives every pass its own time, at the cost of a submission and wait per pass.
  Serial,
};
const char* toString(PassTiming timing);
Result<PassTiming> parsePassTiming(const std::string& name);  // "timestamps", "serial"

class GpuTimer {
 public:
  static Result<GpuTimer> create(Context& ctx, uint32_t maxPasses = 32, PassTiming timing = PassTiming::Timestamps);
  GpuTimer() = default;
  GpuTimer(GpuTimer&&) noexcept = default;
  GpuTimer& operator=(GpuTimer&&) noexcept = default;

  PassTiming timing() const { return timing_; }

  // Call reset() in a command buffer before the first pass.
  void reset(VkCommandBuffer cmd);
  // Records `body` as the pass `name` into the frame's command buffer `cmd` (Timestamps), or
  // (Serial) runs it now in a submission of its own, behind a full barrier: every pass of the
  // frame must go through pass() so that they run in order; what the frame records outside
  // them (barriers, a readback copy) runs when the frame's own command buffer is submitted.
  void pass(VkCommandBuffer cmd, const std::string& name, const std::function<void(VkCommandBuffer)>& body);
  // After the command buffer has completed: the device time of each pass, in recording order;
  // in Serial mode the first failed submission's error.
  Result<std::vector<PassTime>> results(Context& ctx) const;

 private:
  PassTiming timing_ = PassTiming::Timestamps;
  Context* ctx_ = nullptr;              // Serial: submits the passes
  std::vector<double> serialMs_;        // Serial: host-timed, per pass
  Status serialStatus_;
  UniqueQueryPool pool_;
  uint32_t capacity_ = 0;
  std::vector<std::string> names_;
  double periodNs_ = 1.0;
  uint64_t validMask_ = ~0ull;
};

// `timer` may be null: then body(cmd) is simply recorded.
inline void timedPass(GpuTimer* timer, VkCommandBuffer cmd, const std::string& name,
                      const std::function<void(VkCommandBuffer)>& body) {
  if (timer) timer->pass(cmd, name, body);
  else body(cmd);
}

}  // namespace cumulus::vk
