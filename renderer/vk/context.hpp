#pragma once
// The Vulkan instance, the chosen physical device, the logical device and its one queue.
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vk/vk.hpp"

namespace cumulus::vk {

struct ContextOptions {
  // Enable VK_LAYER_KHRONOS_validation and count its messages (also on if CUMULUS_VALIDATION=1).
  bool validation = false;
  // With validation: also enable synchronization validation (hazards between passes).
  bool synchronizationValidation = false;
  // Which device to use: empty = best by type (discrete > integrated > virtual > CPU), a number =
  // index in enumeration order, anything else = case-insensitive substring of the device name.
  // When empty, $CUMULUS_DEVICE is used if set.
  std::string deviceSelector;
  // Longest wait for one submission; past it the submission fails as DeviceLost instead of hanging.
  std::chrono::milliseconds submitTimeout{std::chrono::seconds(120)};
};

// What the selection found out about one physical device.
struct DeviceReport {
  uint32_t index = 0;
  std::string name;
  std::string type;        // "discrete", "integrated", "virtual", "cpu", "other"
  std::string apiVersion;  // "1.3.230"
  std::string driver;      // driver name and info
  int typeRank = 0;        // higher is preferred
  std::vector<std::string> rejections;  // empty when usable
  std::vector<std::string> optionalExtensions;  // optional extensions it has
  bool chosen = false;
};

// Messages from the validation layer / debug messenger, counted by severity.
class ValidationLog {
 public:
  void record(VkDebugUtilsMessageSeverityFlagBitsEXT severity, const char* message);
  uint32_t errors() const { return errors_; }
  uint32_t warnings() const { return warnings_; }
  uint32_t total() const { return errors_ + warnings_; }
  std::vector<std::string> messages() const;  // first kMaxKept warning/error messages
  void clear();

  static constexpr size_t kMaxKept = 64;

 private:
  std::atomic<uint32_t> errors_{0}, warnings_{0};
  mutable std::mutex mutex_;
  std::vector<std::string> kept_;
};

class Context {
 public:
  static Result<std::unique_ptr<Context>> create(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physicalDevice() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queueFamily() const { return queueFamily_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  const std::vector<DeviceReport>& deviceReports() const { return reports_; }
  const DeviceReport& chosenDevice() const;
  bool validationEnabled() const { return validationEnabled_; }
  bool hasExtension(const char* name) const;
  // VK_EXT_rasterization_order_attachment_access with rasterizationOrderColorAttachmentAccess.
  bool rasterOrderColorAccess() const { return rasterOrderColorAccess_; }
  ValidationLog& validationLog() { return log_; }
  const ContextOptions& options() const { return options_; }
  bool lost() const { return lost_; }

  Result<uint32_t> findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags required) const;

  // Records commands with `record`, submits them and waits (bounded by options().submitTimeout).
  Status submitAndWait(const std::function<void(VkCommandBuffer)>& record);

 private:
  Context() = default;
  Status init(const ContextOptions& options);

  ContextOptions options_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queueFamily_ = 0;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_{};
  std::vector<DeviceReport> reports_;
  std::vector<std::string> enabledExtensions_;
  bool validationEnabled_ = false;
  bool rasterOrderColorAccess_ = false;
  bool lost_ = false;
  ValidationLog log_;
  UniqueCommandPool commandPool_;
  UniqueFence fence_;
};

// The one place where what Cumulus needs from a device is listed. Each entry says why.
struct Requirement {
  const char* what;
  const char* why;
};
const std::vector<Requirement>& deviceRequirements();
const std::vector<const char*>& optionalDeviceExtensions();

}  // namespace cumulus::vk
