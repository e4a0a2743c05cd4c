#include "vk/context.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>

#include "common/log.hpp"

namespace cumulus::vk {
namespace {
constexpr uint32_t kStorageImagesPerStage = 8;

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr VkFormat kLutFormat = VK_FORMAT_R32G32B32A32_SFLOAT;

std::string versionString(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

const char* typeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

int typeRank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

VKAPI_ATTR VkBool32 VKAPI_CALL debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  static_cast<ValidationLog*>(user)->record(severity, data && data->pMessage ? data->pMessage : "(no message)");
  return VK_FALSE;  // never abort the call: the counters decide what fails
}

bool hasLayer(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (vkEnumerateInstanceLayerProperties(&n, layers.data()) != VK_SUCCESS) return false;
  return std::any_of(layers.begin(), layers.end(), [&](auto& l) { return std::strcmp(l.layerName, name) == 0; });
}

std::vector<std::string> instanceExtensions(const char* layer) {
  uint32_t n = 0;
  std::vector<std::string> out;
  if (vkEnumerateInstanceExtensionProperties(layer, &n, nullptr) != VK_SUCCESS) return out;
  std::vector<VkExtensionProperties> props(n);
  if (vkEnumerateInstanceExtensionProperties(layer, &n, props.data()) != VK_SUCCESS) return out;
  for (auto& p : props) out.emplace_back(p.extensionName);
  return out;
}

std::vector<std::string> deviceExtensions(VkPhysicalDevice pd) {
  uint32_t n = 0;
  std::vector<std::string> out;
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr) != VK_SUCCESS) return out;
  std::vector<VkExtensionProperties> props(n);
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, props.data()) != VK_SUCCESS) return out;
  for (auto& p : props) out.emplace_back(p.extensionName);
  return out;
}

bool contains(const std::vector<std::string>& v, const char* s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// Checks every requirement of deviceRequirements() against one device. Returns the reasons it
// cannot be used (empty when it can) and the queue family to use.
std::vector<std::string> checkDevice(VkPhysicalDevice pd, uint32_t* queueFamilyOut) {
  std::vector<std::string> why;
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(pd, &props);
  if (props.apiVersion < VK_API_VERSION_1_3)
    why.push_back("supports Vulkan " + versionString(props.apiVersion) + ", needs 1.3");

  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> families(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, families.data());
  bool foundQueue = false, foundTimestamps = false;
  for (uint32_t i = 0; i < nq; ++i) {
    const VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
    if ((families[i].queueFlags & need) != need) continue;
    foundQueue = true;
    if (families[i].timestampValidBits == 0) continue;
    foundTimestamps = true;
    *queueFamilyOut = i;
    break;
  }
  if (!foundQueue) why.push_back("has no queue family with both graphics and compute");
  else if (!foundTimestamps) why.push_back("its graphics+compute queue has no timestamp support");
  if (props.limits.timestampPeriod <= 0.0f) why.push_back("reports no timestamp period");
  // The cloud composite, the shafts and the portable blend each bind 8 storage images (Vulkan
  // guarantees 4).
  if (props.limits.maxPerStageDescriptorStorageImages < kStorageImagesPerStage)
    why.push_back("allows " + std::to_string(props.limits.maxPerStageDescriptorStorageImages) + " storage images per shader stage, " +
                  "fewer than the cloud passes' " + std::to_string(kStorageImagesPerStage));

  if (props.apiVersion >= VK_API_VERSION_1_3) {
    VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &f13, {}};
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    if (!f13.synchronization2) why.push_back("lacks the synchronization2 feature");
    if (!f13.dynamicRendering) why.push_back("lacks the dynamicRendering feature");
    if (!f13.maintenance4) why.push_back("lacks the maintenance4 feature");
  }
  VkFormatProperties fp;
  vkGetPhysicalDeviceFormatProperties(pd, kLutFormat, &fp);
  const VkFormatFeatureFlags needFmt = VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT | VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT |
                                       VK_FORMAT_FEATURE_TRANSFER_SRC_BIT | VK_FORMAT_FEATURE_TRANSFER_DST_BIT;
  if ((fp.optimalTilingFeatures & needFmt) != needFmt)
    why.push_back("cannot use R32G32B32A32_SFLOAT as storage image, colour attachment and transfer source/target");
  const VkFormatFeatureFlags needLut = VK_FORMAT_FEATURE_SAMPLED_IMAGE_BIT | VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT |
                                       VK_FORMAT_FEATURE_TRANSFER_DST_BIT;
  vkGetPhysicalDeviceFormatProperties(pd, VK_FORMAT_R16_SFLOAT, &fp);
  if ((fp.optimalTilingFeatures & needLut) != needLut) why.push_back("cannot sample R16_SFLOAT images with linear filtering");
  return why;
}

}  // namespace

const std::vector<Requirement>& deviceRequirements() {
  static const std::vector<Requirement> r = {
      {"Vulkan 1.3", "dynamic rendering and synchronization2 are core there"},
      {"a queue with graphics and compute", "one queue runs every pass in order; no cross-queue sync"},
      {"timestamps on that queue", "every pass reports its device time"},
      {"synchronization2", "all barriers use vkCmdPipelineBarrier2"},
      {"dynamicRendering", "graphics passes render without VkRenderPass objects"},
      {"maintenance4", "glslang's SPIR-V 1.6 output declares workgroup sizes with LocalSizeId"},
      {"R32G32B32A32_SFLOAT storage/colour/transfer", "atmosphere LUTs and the HDR frame are float32 RGBA"},
      {"R16_SFLOAT sampled with linear filtering", "the reference-particle LUTs are 3D textures filtered in hardware"},
      {"8 storage images per shader stage", "the cloud composite, the light shafts and the portable blend bind 8 each"},
  };
  return r;
}

const std::vector<const char*>& optionalDeviceExtensions() {
  // Used when present, worked around when absent.
  static const std::vector<const char*> e = {"VK_EXT_rasterization_order_attachment_access"};
  return e;
}

void ValidationLog::record(VkDebugUtilsMessageSeverityFlagBitsEXT severity, const char* message) {
  // Errors are logged as errors, so a --quiet run with --validation still shows them.
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    ++errors_;
    log::error(std::string("vulkan: ") + message);
  } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ++warnings_;
    log::warn(std::string("vulkan: ") + message);
  } else {
    return;  // info and verbose are the loader's chatter, not findings
  }
  std::lock_guard lock(mutex_);
  if (kept_.size() < kMaxKept) kept_.emplace_back(message);
}

std::vector<std::string> ValidationLog::messages() const {
  std::lock_guard lock(mutex_);
  return kept_;
}

void ValidationLog::clear() {
  std::lock_guard lock(mutex_);
  kept_.clear();
  errors_ = 0;
  warnings_ = 0;
}

Result<std::unique_ptr<Context>> Context::create(const ContextOptions& options) {
  std::unique_ptr<Context> ctx(new Context());
  if (auto s = ctx->init(options); !s) return s.error();
  return ctx;
}

Status Context::init(const ContextOptions& optionsIn) {
  options_ = optionsIn;
  if (const char* v = std::getenv("CUMULUS_VALIDATION"); v && std::strcmp(v, "1") == 0) options_.validation = true;
  if (options_.deviceSelector.empty())
    if (const char* d = std::getenv("CUMULUS_DEVICE"); d && *d) options_.deviceSelector = d;

  // Instance.
  std::vector<const char*> layers, exts;
  const auto available = instanceExtensions(nullptr);
  const bool haveDebugUtils = contains(available, VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  if (haveDebugUtils) exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  const VkValidationFeatureEnableEXT syncEnable = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  bool chainFeatures = false;
  if (options_.validation) {
    if (!hasLayer(kValidationLayer))
      return makeError(ErrorKind::Unsupported, std::string(kValidationLayer) +
                                                   " was requested but is not installed (Debian: vulkan-validationlayers)");
    if (!haveDebugUtils) return makeError(ErrorKind::Unsupported, "validation needs VK_EXT_debug_utils");
    layers.push_back(kValidationLayer);
    validationEnabled_ = true;
    if (options_.synchronizationValidation) {
      if (!contains(instanceExtensions(kValidationLayer), VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME))
        return makeError(ErrorKind::Unsupported, "synchronization validation needs VK_EXT_validation_features");
      exts.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
      features.enabledValidationFeatureCount = 1;
      features.pEnabledValidationFeatures = &syncEnable;
      chainFeatures = true;
    }
  }
  VkDebugUtilsMessengerCreateInfoEXT messengerInfo{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messengerInfo.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messengerInfo.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messengerInfo.pfnUserCallback = debugCallback;
  messengerInfo.pUserData = &log_;
  messengerInfo.pNext = chainFeatures ? &features : nullptr;

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "cumulus";
  app.pEngineName = "cumulus";
  app.apiVersion = VK_API_VERSION_1_3;
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  ici.enabledLayerCount = uint32_t(layers.size());
  ici.ppEnabledLayerNames = layers.data();
  ici.enabledExtensionCount = uint32_t(exts.size());
  ici.ppEnabledExtensionNames = exts.data();
  // Chaining the messenger into instance creation also reports problems in vkCreateInstance.
  if (validationEnabled_) ici.pNext = &messengerInfo;
  VK_TRY(vkCreateInstance(&ici, nullptr, &instance_), "vkCreateInstance");
  if (validationEnabled_) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) return makeError(ErrorKind::Unsupported, "vkCreateDebugUtilsMessengerEXT is missing");
    messengerInfo.pNext = nullptr;
    VK_TRY(create(instance_, &messengerInfo, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
  }

  // Physical devices: report on every one, then pick.
  uint32_t count = 0;
  VK_TRY(vkEnumeratePhysicalDevices(instance_, &count, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> devices(count);
  VK_TRY(vkEnumeratePhysicalDevices(instance_, &count, devices.data()), "vkEnumeratePhysicalDevices");
  if (count == 0)
    return makeError(ErrorKind::Unsupported,
                     "no Vulkan device found (is a driver installed? Debian: mesa-vulkan-drivers for lavapipe)");
  std::vector<uint32_t> families(count, 0);
  for (uint32_t i = 0; i < count; ++i) {
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    p2.pNext = &driver;
    vkGetPhysicalDeviceProperties2(devices[i], &p2);
    DeviceReport r;
    r.index = i;
    r.name = p2.properties.deviceName;
    r.type = typeName(p2.properties.deviceType);
    r.typeRank = typeRank(p2.properties.deviceType);
    r.apiVersion = versionString(p2.properties.apiVersion);
    r.driver = std::string(driver.driverName) + " " + driver.driverInfo;
    r.rejections = checkDevice(devices[i], &families[i]);
    const auto dexts = deviceExtensions(devices[i]);
    for (const char* e : optionalDeviceExtensions())
      if (contains(dexts, e)) r.optionalExtensions.emplace_back(e);
    reports_.push_back(std::move(r));
  }

  int chosen = -1;
  const std::string& sel = options_.deviceSelector;
  if (!sel.empty()) {
    const bool numeric = std::all_of(sel.begin(), sel.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    for (auto& r : reports_) {
      const bool match = numeric ? (std::to_string(r.index) == sel) : (lower(r.name).find(lower(sel)) != std::string::npos);
      if (!match) {
        r.rejections.push_back("not selected by device selector '" + sel + "'");
        continue;
      }
      if (chosen < 0 && r.rejections.empty()) chosen = int(r.index);
    }
  } else {
    for (auto& r : reports_) {
      if (!r.rejections.empty()) continue;
      if (chosen < 0 || r.typeRank > reports_[size_t(chosen)].typeRank) chosen = int(r.index);
    }
    for (auto& r : reports_)
      if (r.rejections.empty() && int(r.index) != chosen) r.rejections.push_back("a preferred device type was chosen");
  }
  if (chosen < 0) {
    std::string msg = "no usable Vulkan device";
    if (!sel.empty()) msg += " matches selector '" + sel + "'";
    msg += ":";
    for (auto& r : reports_) {
      msg += "\n  [" + std::to_string(r.index) + "] " + r.name + " (" + r.type + "):";
      for (auto& why : r.rejections) msg += " " + why + ";";
    }
    return makeError(ErrorKind::Unsupported, msg);
  }
  reports_[size_t(chosen)].chosen = true;
  physical_ = devices[size_t(chosen)];
  queueFamily_ = families[size_t(chosen)];
  vkGetPhysicalDeviceProperties(physical_, &properties_);
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);

  // Logical device.
  float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = queueFamily_;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  for (auto& e : reports_[size_t(chosen)].optionalExtensions) enabledExtensions_.push_back(e);
  std::vector<const char*> dext;
  for (auto& e : enabledExtensions_) dext.push_back(e.c_str());
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  f13.synchronization2 = VK_TRUE;
  f13.dynamicRendering = VK_TRUE;
  f13.maintenance4 = VK_TRUE;
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &f13, {}};
  // Ordered read-modify-write of colour attachments (volume-aware blending's fast path): the
  // extension alone is not enough, its feature must be supported and enabled too.
  VkPhysicalDeviceRasterizationOrderAttachmentAccessFeaturesEXT roaa{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RASTERIZATION_ORDER_ATTACHMENT_ACCESS_FEATURES_EXT};
  if (hasExtension(VK_EXT_RASTERIZATION_ORDER_ATTACHMENT_ACCESS_EXTENSION_NAME)) {
    VkPhysicalDeviceFeatures2 q{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &roaa, {}};
    vkGetPhysicalDeviceFeatures2(physical_, &q);
    roaa.pNext = nullptr;
    roaa.rasterizationOrderDepthAttachmentAccess = VK_FALSE;
    roaa.rasterizationOrderStencilAttachmentAccess = VK_FALSE;
    rasterOrderColorAccess_ = roaa.rasterizationOrderColorAttachmentAccess == VK_TRUE;
    if (rasterOrderColorAccess_) f13.pNext = &roaa;
  }
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.pNext = &f2;
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  dci.enabledExtensionCount = uint32_t(dext.size());
  dci.ppEnabledExtensionNames = dext.data();
  VK_TRY(vkCreateDevice(physical_, &dci, nullptr, &device_), "vkCreateDevice");
  vkGetDeviceQueue(device_, queueFamily_, 0, &queue_);

  VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpci.queueFamilyIndex = queueFamily_;
  VkCommandPool pool;
  VK_TRY(vkCreateCommandPool(device_, &cpci, nullptr, &pool), "vkCreateCommandPool");
  commandPool_ = UniqueCommandPool(device_, pool);
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence;
  VK_TRY(vkCreateFence(device_, &fci, nullptr, &fence), "vkCreateFence");
  fence_ = UniqueFence(device_, fence);
  return {};
}

Context::~Context() {
  if (device_) {
    // A lost device may never go idle; destruction proceeds regardless.
    if (!lost_) {
      (void)vkDeviceWaitIdle(device_);
    } else {
      // After a timeout the work may still be running; give it a bounded time to finish so the
      // device is not destroyed under it (a truly hung device is destroyed regardless).
      VkFence fence = fence_.get();
      (void)vkWaitForFences(device_, 1, &fence, VK_TRUE, 10'000'000'000ull);
    }
    fence_.reset();
    commandPool_.reset();
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

const DeviceReport& Context::chosenDevice() const {
  for (auto& r : reports_)
    if (r.chosen) return r;
  return reports_.front();  // unreachable after a successful init
}

bool Context::hasExtension(const char* name) const {
  return std::find(enabledExtensions_.begin(), enabledExtensions_.end(), name) != enabledExtensions_.end();
}

Result<uint32_t> Context::findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags required) const {
  for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
    if ((typeBits & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & required) == required) return i;
  return makeError(ErrorKind::Unsupported, "no memory type with the required properties");
}

Status Context::submitAndWait(const std::function<void(VkCommandBuffer)>& record) {
  if (lost_) return makeError(ErrorKind::DeviceLost, "the device was lost by an earlier submission; recreate the context");
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = commandPool_.get();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  VK_TRY(vkAllocateCommandBuffers(device_, &ai, &cmd), "vkAllocateCommandBuffers");
  // A command buffer still pending after a timeout must not be freed; it is left to the pool,
  // and the context refuses further work (the owner recreates it).
  struct Free {
    VkDevice d; VkCommandPool p; VkCommandBuffer c; bool pending = false;
    ~Free() { if (!pending) vkFreeCommandBuffers(d, p, 1, &c); }
  } freeCmd{device_, commandPool_.get(), cmd};
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_TRY(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
  record(cmd);
  VK_TRY(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
  VkFence fence = fence_.get();
  VK_TRY(vkResetFences(device_, 1, &fence), "vkResetFences");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  VK_TRY(vkQueueSubmit(queue_, 1, &si, fence), "vkQueueSubmit");
  const uint64_t timeoutNs = uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(options_.submitTimeout).count());
  VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, timeoutNs);
  if (r == VK_TIMEOUT || r == VK_ERROR_DEVICE_LOST) {
    lost_ = true;
    freeCmd.pending = true;
  }
  if (r == VK_TIMEOUT)
    return makeError(ErrorKind::DeviceLost, "GPU work did not finish within " +
                                                std::to_string(options_.submitTimeout.count()) + " ms");
  VK_TRY(r, "vkWaitForFences");
  return {};
}

}  // namespace cumulus::vk
