#pragma once
// Minimal leveled logging to stderr. Output images never depend on it.
#include <string>

namespace cumulus::log {
enum class Level { Debug = 0, Info = 1, Warn = 2, Error = 3, Quiet = 4 };
void setLevel(Level level);
Level level();
void write(Level level, const std::string& message);
inline void debug(const std::string& m) { write(Level::Debug, m); }
inline void info(const std::string& m) { write(Level::Info, m); }
inline void warn(const std::string& m) { write(Level::Warn, m); }
inline void error(const std::string& m) { write(Level::Error, m); }
}  // namespace cumulus::log
