#include "common/result.hpp"

namespace cumulus {
const char* toString(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::InvalidArgument: return "invalid argument";
    case ErrorKind::NotFound: return "not found";
    case ErrorKind::Unsupported: return "unsupported";
    case ErrorKind::DeviceLost: return "device lost";
    case ErrorKind::Io: return "i/o error";
    case ErrorKind::Corrupt: return "corrupt data";
    case ErrorKind::Cancelled: return "cancelled";
    case ErrorKind::Internal: return "internal error";
  }
  return "unknown";
}
}  // namespace cumulus
