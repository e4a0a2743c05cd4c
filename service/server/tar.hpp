#pragma once
// A deterministic POSIX ustar writer for the results of multi-frame jobs: entries in name order,
// mode 0644, uid/gid 0 with empty owner names, mtime 0, so the same files always give the same
// archive bytes. Regular files only; names up to 100 bytes (no prefix field), sizes below 8 GiB.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/result.hpp"

namespace cumulus::service {

inline constexpr size_t kTarBlock = 512;

// The 512-byte ustar header of a regular file `name` of `size` bytes.
Result<std::array<uint8_t, kTarBlock>> tarHeader(const std::string& name, uint64_t size);

struct TarEntry {
  std::string name;             // the name inside the archive
  std::filesystem::path file;   // where its bytes are
};

// Writes the archive of `entries` (sorted by name here) to a temporary file next to `path`,
// flushes it and renames it over `path`: a reader sees no archive or the complete one.
Status writeTarAtomic(const std::filesystem::path& path, std::vector<TarEntry> entries);

}  // namespace cumulus::service
