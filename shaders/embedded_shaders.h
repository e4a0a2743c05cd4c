#pragma once
// Access to the SPIR-V modules compiled from shaders/ and embedded at build time.
#include <cstdint>
#include <span>
#include <string_view>

namespace cumulus::shaders {
// Returns the SPIR-V words of the shader compiled from shaders/<name> (for example
// "atmosphere/sky.frag"), or an empty span when no such shader was embedded.
std::span<const uint32_t> find(std::string_view name);
}  // namespace cumulus::shaders
