#include "common/blob_cache.hpp"

#include <cstdlib>
#include <cstring>

#include "common/files.hpp"
#include "common/hash.hpp"

namespace cumulus {
namespace {
constexpr char kMagic[8] = {'C', 'U', 'M', 'U', 'L', 'U', 'T', '\0'};
struct FileHeader {
  char magic[8];
  uint32_t formatVersion;
  uint32_t payloadCrc32;
  uint64_t key;
  uint64_t payloadSize;
};
static_assert(sizeof(FileHeader) == 32);
}  // namespace

std::filesystem::path BlobCache::resolveDir(const std::string& override) {
  if (!override.empty()) return override;
  if (const char* e = std::getenv("CUMULUS_CACHE_DIR"); e && *e) return e;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::filesystem::path(x) / "cumulus";
  if (const char* h = std::getenv("HOME"); h && *h) return std::filesystem::path(h) / ".cache" / "cumulus";
  return ".cumulus-cache";
}

std::filesystem::path BlobCache::pathFor(std::string_view name, uint64_t key) const {
  return dir_ / (std::string(name) + "-" + toHex64(key) + ".lut");
}

Result<std::vector<uint8_t>> BlobCache::load(std::string_view name, uint64_t key) const {
  const auto path = pathFor(name, key);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return makeError(ErrorKind::NotFound, "no cached '" + std::string(name) + "' at " + path.string());
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  auto corrupt = [&](const std::string& why) -> Error {
    std::filesystem::remove(path, ec);
    return makeError(ErrorKind::Corrupt, "cached '" + std::string(name) + "' at " + path.string() + " " + why);
  };
  if (bytes->size() < sizeof(FileHeader)) return corrupt("is truncated");
  FileHeader h;
  std::memcpy(&h, bytes->data(), sizeof h);
  if (std::memcmp(h.magic, kMagic, sizeof kMagic) != 0) return corrupt("is not a Cumulus cache file");
  if (h.formatVersion != kFileFormatVersion) return corrupt("has file format " + std::to_string(h.formatVersion));
  if (h.key != key) return corrupt("holds a different key");
  if (h.payloadSize != bytes->size() - sizeof(FileHeader)) return corrupt("has the wrong size");
  const uint8_t* payload = bytes->data() + sizeof(FileHeader);
  if (crc32(payload, h.payloadSize) != h.payloadCrc32) return corrupt("fails its checksum");
  return std::vector<uint8_t>(payload, payload + h.payloadSize);
}

Status BlobCache::store(std::string_view name, uint64_t key, const void* data, size_t size) const {
  FileHeader h{};
  std::memcpy(h.magic, kMagic, sizeof kMagic);
  h.formatVersion = kFileFormatVersion;
  h.payloadCrc32 = crc32(data, size);
  h.key = key;
  h.payloadSize = size;
  std::vector<uint8_t> file(sizeof h + size);
  std::memcpy(file.data(), &h, sizeof h);
  if (size) std::memcpy(file.data() + sizeof h, data, size);
  return writeFileAtomic(pathFor(name, key), file);
}

}  // namespace cumulus
