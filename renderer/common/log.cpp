#include "common/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace cumulus::log {
namespace {
std::atomic<Level> gLevel{Level::Info};
std::mutex gMutex;
}  // namespace
void setLevel(Level l) { gLevel = l; }
Level level() { return gLevel; }
void write(Level l, const std::string& message) {
  if (l < gLevel.load()) return;
  static const char* kNames[] = {"debug", "info", "warning", "error"};
  std::lock_guard lock(gMutex);
  std::fprintf(stderr, "cumulus: %s: %s\n", kNames[int(l)], message.c_str());
}
}  // namespace cumulus::log
