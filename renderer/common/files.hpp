#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/result.hpp"

namespace cumulus {

Result<std::vector<uint8_t>> readFileBytes(const std::filesystem::path& path);
Result<std::string> readFileText(const std::filesystem::path& path);

// Writes `data` to a unique temporary file next to `path`, flushes it, and renames it over
// `path`: readers see either the old file or the complete new one, never a partial file, and
// two writers racing on the same path each rename a complete file.
Status writeFileAtomic(const std::filesystem::path& path, const void* data, size_t size);
inline Status writeFileAtomic(const std::filesystem::path& path, const std::vector<uint8_t>& data) {
  return writeFileAtomic(path, data.data(), data.size());
}

// A unique temporary path next to `path` (same directory, so rename() is atomic).
std::filesystem::path tempPathFor(const std::filesystem::path& path);

// Renames `from` to `to`, removing `from` on failure.
Status commitTempFile(const std::filesystem::path& from, const std::filesystem::path& to);

uint32_t crc32(const void* data, size_t size);

}  // namespace cumulus
