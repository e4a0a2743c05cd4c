#pragma once
// The `cumulus` command line: each command returns the process exit code
// (0 success, 1 runtime failure, 2 bad usage or invalid input).
#include <string>
#include <vector>

namespace cumulus::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

int run(const std::vector<std::string>& args);

}  // namespace cumulus::cli
