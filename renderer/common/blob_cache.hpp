#pragma once
// On-disk cache of precomputed tables. One file per (name, key); the key is a hash of every
// parameter that shapes the table plus its format version, so a changed parameter or format
// simply misses. Files are written to a temp name and renamed (two processes filling the cache
// at once each rename a complete file), and carry a header with a CRC32 of the payload that is
// verified on every load: a truncated, corrupt or foreign file is reported, never returned.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"

namespace cumulus {

class BlobCache {
 public:
  // The cache directory: `override` if non-empty, else $CUMULUS_CACHE_DIR, else
  // $XDG_CACHE_HOME/cumulus, else $HOME/.cache/cumulus, else ./.cumulus-cache.
  static std::filesystem::path resolveDir(const std::string& override = {});

  explicit BlobCache(std::filesystem::path dir) : dir_(std::move(dir)) {}

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path pathFor(std::string_view name, uint64_t key) const;

  // NotFound when there is no file; Corrupt when the file exists but fails verification (the
  // file is then removed so the next store replaces it).
  Result<std::vector<uint8_t>> load(std::string_view name, uint64_t key) const;
  Status store(std::string_view name, uint64_t key, const void* data, size_t size) const;

  static constexpr uint32_t kFileFormatVersion = 1;

 private:
  std::filesystem::path dir_;
};

}  // namespace cumulus
