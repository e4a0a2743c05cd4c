#include "service/server/tar.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "common/files.hpp"

namespace cumulus::service {
namespace {

// `value` in octal, zero-padded to width - 1 digits and NUL-terminated, at `field`.
void octal(uint8_t* field, size_t width, uint64_t value) {
  std::snprintf(reinterpret_cast<char*>(field), width, "%0*llo", int(width - 1), static_cast<unsigned long long>(value));
}

// Writes all of `size` bytes to `fd`.
bool writeAll(int fd, const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= size_t(n);
  }
  return true;
}

}  // namespace

Result<std::array<uint8_t, kTarBlock>> tarHeader(const std::string& name, uint64_t size) {
  if (name.empty() || name.size() > 100)
    return makeError(ErrorKind::InvalidArgument, "tar entry name must be 1 to 100 bytes: '" + name + "'");
  if (size >= (uint64_t(1) << 33)) return makeError(ErrorKind::InvalidArgument, "tar entry '" + name + "' is 8 GiB or more");
  std::array<uint8_t, kTarBlock> h{};
  std::memcpy(h.data(), name.data(), name.size());  // name[100]
  octal(h.data() + 100, 8, 0644);                    // mode
  octal(h.data() + 108, 8, 0);                       // uid
  octal(h.data() + 116, 8, 0);                       // gid
  octal(h.data() + 124, 12, size);                   // size
  octal(h.data() + 136, 12, 0);                      // mtime: the epoch, always
  h[156] = '0';                                      // typeflag: regular file
  std::memcpy(h.data() + 257, "ustar", 6);           // magic "ustar\0"
  std::memcpy(h.data() + 263, "00", 2);              // version
  octal(h.data() + 329, 8, 0);                       // devmajor
  octal(h.data() + 337, 8, 0);                       // devminor
  // The checksum is the byte sum of the header with its own field read as eight spaces; it is
  // stored as six octal digits, a NUL and a space.
  std::memset(h.data() + 148, ' ', 8);
  unsigned sum = 0;
  for (uint8_t b : h) sum += b;
  std::snprintf(reinterpret_cast<char*>(h.data() + 148), 8, "%06o", sum);
  h[155] = ' ';
  return h;
}

Status writeTarAtomic(const std::filesystem::path& path, std::vector<TarEntry> entries) {
  std::sort(entries.begin(), entries.end(), [](const TarEntry& a, const TarEntry& b) { return a.name < b.name; });
  const auto tmp = tempPathFor(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return makeError(ErrorKind::Io, "cannot create '" + tmp.string() + "': " + std::strerror(errno));
  auto fail = [&](const std::string& why) -> Status {
    ::close(fd);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return makeError(ErrorKind::Io, "writing the archive '" + path.string() + "': " + why);
  };
  static const std::array<uint8_t, kTarBlock> zeros{};
  std::vector<char> buffer(1 << 20);
  for (const auto& e : entries) {
    std::error_code ec;
    const uint64_t size = std::filesystem::file_size(e.file, ec);
    if (ec) return fail("cannot read the size of '" + e.file.string() + "': " + ec.message());
    auto header = tarHeader(e.name, size);
    if (!header) return fail(header.error().message);
    if (!writeAll(fd, header->data(), header->size())) return fail(std::strerror(errno));
    std::ifstream in(e.file, std::ios::binary);
    uint64_t copied = 0;
    while (in && copied < size) {
      in.read(buffer.data(), std::streamsize(std::min<uint64_t>(buffer.size(), size - copied)));
      const auto n = size_t(in.gcount());
      if (n == 0 || !writeAll(fd, buffer.data(), n)) break;
      copied += n;
    }
    if (copied != size) return fail("cannot copy '" + e.file.string() + "' (it changed or is unreadable)");
    if (const size_t pad = size_t((kTarBlock - size % kTarBlock) % kTarBlock); pad && !writeAll(fd, zeros.data(), pad))
      return fail(std::strerror(errno));
  }
  // The end of the archive: two zero blocks.
  if (!writeAll(fd, zeros.data(), kTarBlock) || !writeAll(fd, zeros.data(), kTarBlock)) return fail(std::strerror(errno));
  if (::fsync(fd) != 0) return fail(std::strerror(errno));
  if (::close(fd) != 0) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return makeError(ErrorKind::Io, "cannot flush '" + tmp.string() + "'");
  }
  return commitTempFile(tmp, path);
}

}  // namespace cumulus::service
