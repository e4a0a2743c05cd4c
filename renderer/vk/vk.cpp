#include "vk/vk.hpp"

#include <string>

namespace cumulus::vk {

const char* resultName(VkResult r) {
  switch (r) {
#define CASE(x) case x: return #x;
    CASE(VK_SUCCESS) CASE(VK_NOT_READY) CASE(VK_TIMEOUT) CASE(VK_EVENT_SET) CASE(VK_EVENT_RESET)
    CASE(VK_INCOMPLETE) CASE(VK_ERROR_OUT_OF_HOST_MEMORY) CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    CASE(VK_ERROR_INITIALIZATION_FAILED) CASE(VK_ERROR_DEVICE_LOST) CASE(VK_ERROR_MEMORY_MAP_FAILED)
    CASE(VK_ERROR_LAYER_NOT_PRESENT) CASE(VK_ERROR_EXTENSION_NOT_PRESENT) CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    CASE(VK_ERROR_INCOMPATIBLE_DRIVER) CASE(VK_ERROR_TOO_MANY_OBJECTS) CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    CASE(VK_ERROR_FRAGMENTED_POOL) CASE(VK_ERROR_OUT_OF_POOL_MEMORY) CASE(VK_ERROR_UNKNOWN)
#undef CASE
    default: return "VkResult(unknown)";
  }
}

Status check(VkResult r, const char* what) {
  if (r == VK_SUCCESS) return {};
  ErrorKind kind = ErrorKind::Internal;
  if (r == VK_ERROR_DEVICE_LOST || r == VK_TIMEOUT) kind = ErrorKind::DeviceLost;
  else if (r == VK_ERROR_FEATURE_NOT_PRESENT || r == VK_ERROR_EXTENSION_NOT_PRESENT ||
           r == VK_ERROR_LAYER_NOT_PRESENT || r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_FORMAT_NOT_SUPPORTED)
    kind = ErrorKind::Unsupported;
  return makeError(kind, std::string(what) + " failed: " + resultName(r));
}

}  // namespace cumulus::vk
