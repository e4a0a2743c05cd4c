#pragma once
// Configuration of the HTTP render service: defaults, then environment variables, then flags
// (a flag wins over its variable). Every limit that protects the process from a caller lives here.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "core/renderer.hpp"

namespace cumulus::service {

struct ServerConfig {
  std::string address = "127.0.0.1";  // loopback by default: exposing the service is a decision
  int port = 8080;                      // 0: any free port (tests)
  int httpThreads = 8;                  // connections served at once (parse, validate, wait)
  size_t queueDepth = 8;                // renders waiting for the worker; more -> 429
  std::string cacheDir;                 // LUT cache; empty: BlobCache::resolveDir()
  bool useCache = true;
  // A base64 weather map may be up to kMaxStringBytes; the rest of a request is tiny.
  size_t maxBodyBytes = kMaxStringBytes + (1u << 20);
  int64_t maxPixels = 3840 * 2160;      // width x height; a float image of this is 133 MB
  int deadlineMs = 60000;               // longest a request waits for its image (queue + render)
  std::string device;                   // device index or name substring; empty: the default
  bool validation = false;              // Khronos validation layer (slow; for debugging)
  bool quiet = false;                   // no per-request log lines
  // Jobs (/v1/jobs): where their records and results live; empty: defaultResultsDir().
  std::string resultsDir;
  size_t maxQueuedJobs = 16;                       // jobs waiting to run; more -> 429
  int64_t maxJobPixels = int64_t(8192) * 4096;     // width x height of a job's image (an 8192 x 4096 panorama)
};

// $XDG_STATE_HOME/cumulus/results, else $HOME/.local/state/cumulus/results, else ./cumulus-results:
// results are state to keep, not a cache to wipe.
std::string defaultResultsDir(const std::function<const char*(const char*)>& getenv);

// One line per option, for --help and error messages.
const char* serverUsage();

// Parses `args` (without the program name) over the environment read through `getenv`.
// Unknown options, missing values and values out of range -> InvalidArgument naming the option
// or variable. "--help" -> NotFound (the caller prints serverUsage()).
Result<ServerConfig> parseServerConfig(const std::vector<std::string>& args,
                                       const std::function<const char*(const char*)>& getenv);

// Renderer options of the configuration (device, cache, validation).
RendererOptions rendererOptions(const ServerConfig& config);

}  // namespace cumulus::service
