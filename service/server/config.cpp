#include "service/server/config.hpp"

#include <cerrno>
#include <cstdlib>
#include <limits>
#include <optional>

namespace cumulus::service {
namespace {

const char* kUsage = R"(usage: cumulus-server [options]

Serves POST /v1/render (JSON scene in, PNG or EXR out), the jobs API /v1/jobs (panoramas, cube
maps and sequences rendered in the background, results kept on disk), /healthz, /readyz,
/metrics and /openapi.json. Every option can also be set by the environment variable in
brackets; the flag wins.

  --address ADDR         listen address (127.0.0.1) [CUMULUS_ADDRESS]
  --port N               TCP port, 0 = any free port (8080) [CUMULUS_PORT]
  --threads N            HTTP threads, 1..256 (8) [CUMULUS_HTTP_THREADS]
  --queue-depth N        renders waiting for the GPU worker, 1..1024; beyond: 429 (8) [CUMULUS_QUEUE_DEPTH]
  --deadline-ms N        longest a request waits for its image, 100..3600000 (60000) [CUMULUS_DEADLINE_MS]
  --max-body-bytes N     largest request body; beyond: 413 (25165824 + 1048576) [CUMULUS_MAX_BODY_BYTES]
  --max-pixels N         largest output.width x output.height; beyond: 422 (8294400) [CUMULUS_MAX_PIXELS]
  --cache-dir DIR        LUT cache directory (default $XDG_CACHE_HOME/cumulus or ~/.cache/cumulus)
                         [CUMULUS_CACHE_DIR]
  --no-cache             neither read nor write the LUT cache (the cloud tables then take ~40 s at start)
  --results-dir DIR      jobs' records and results, kept across restarts (default $XDG_STATE_HOME/cumulus/results,
                         ~/.local/state/cumulus/results or ./cumulus-results); one server per directory
                         [CUMULUS_RESULTS_DIR]
  --max-queued-jobs N    jobs waiting to run, 1..100000; beyond: 429 (16) [CUMULUS_MAX_QUEUED_JOBS]
  --max-job-pixels N     largest output.width x output.height of a job; beyond: 422 (33554432)
                         [CUMULUS_MAX_JOB_PIXELS]
  --device SELECTOR      Vulkan device index or name substring [CUMULUS_DEVICE]
  --validation           Khronos validation layer on [CUMULUS_VALIDATION=1]
  --quiet                no per-request log lines
  --help                 this text
)";

struct IntOption {
  const char* flag;
  const char* env;
  int64_t lo, hi;
  std::function<void(ServerConfig&, int64_t)> set;
};

const std::vector<IntOption>& intOptions() {
  static const std::vector<IntOption> options = {
      {"--port", "CUMULUS_PORT", 0, 65535, [](ServerConfig& c, int64_t v) { c.port = int(v); }},
      {"--threads", "CUMULUS_HTTP_THREADS", 1, 256, [](ServerConfig& c, int64_t v) { c.httpThreads = int(v); }},
      {"--queue-depth", "CUMULUS_QUEUE_DEPTH", 1, 1024, [](ServerConfig& c, int64_t v) { c.queueDepth = size_t(v); }},
      {"--deadline-ms", "CUMULUS_DEADLINE_MS", 100, 3600000, [](ServerConfig& c, int64_t v) { c.deadlineMs = int(v); }},
      {"--max-body-bytes", "CUMULUS_MAX_BODY_BYTES", 1024, int64_t(1) << 32,
       [](ServerConfig& c, int64_t v) { c.maxBodyBytes = size_t(v); }},
      {"--max-pixels", "CUMULUS_MAX_PIXELS", 1, int64_t(16384) * 16384,
       [](ServerConfig& c, int64_t v) { c.maxPixels = v; }},
      {"--max-queued-jobs", "CUMULUS_MAX_QUEUED_JOBS", 1, 100000,
       [](ServerConfig& c, int64_t v) { c.maxQueuedJobs = size_t(v); }},
      {"--max-job-pixels", "CUMULUS_MAX_JOB_PIXELS", 1, int64_t(16384) * 16384,
       [](ServerConfig& c, int64_t v) { c.maxJobPixels = v; }},
  };
  return options;
}

struct StringOption {
  const char* flag;
  const char* env;
  std::function<void(ServerConfig&, const std::string&)> set;
};

const std::vector<StringOption>& stringOptions() {
  static const std::vector<StringOption> options = {
      {"--address", "CUMULUS_ADDRESS", [](ServerConfig& c, const std::string& v) { c.address = v; }},
      {"--cache-dir", "CUMULUS_CACHE_DIR", [](ServerConfig& c, const std::string& v) { c.cacheDir = v; }},
      {"--device", "CUMULUS_DEVICE", [](ServerConfig& c, const std::string& v) { c.device = v; }},
      {"--results-dir", "CUMULUS_RESULTS_DIR", [](ServerConfig& c, const std::string& v) { c.resultsDir = v; }},
  };
  return options;
}

std::optional<int64_t> parseInt(const std::string& text, int64_t lo, int64_t hi) {
  if (text.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v < lo || v > hi) return std::nullopt;
  return int64_t(v);
}

Error badValue(const std::string& name, const IntOption& o, const std::string& value) {
  return makeError(ErrorKind::InvalidArgument, name + " must be an integer in [" + std::to_string(o.lo) + ", " +
                                                   std::to_string(o.hi) + "], got '" + value + "'");
}

}  // namespace

const char* serverUsage() { return kUsage; }

std::string defaultResultsDir(const std::function<const char*(const char*)>& getenv) {
  if (const char* state = getenv("XDG_STATE_HOME"); state && *state == '/') return std::string(state) + "/cumulus/results";
  if (const char* home = getenv("HOME"); home && *home) return std::string(home) + "/.local/state/cumulus/results";
  return "cumulus-results";
}

Result<ServerConfig> parseServerConfig(const std::vector<std::string>& args,
                                       const std::function<const char*(const char*)>& getenv) {
  ServerConfig c;
  for (const auto& o : intOptions())
    if (const char* v = getenv(o.env)) {
      auto n = parseInt(v, o.lo, o.hi);
      if (!n) return badValue(std::string("$") + o.env, o, v);
      o.set(c, *n);
    }
  for (const auto& o : stringOptions())
    if (const char* v = getenv(o.env); v && *v) o.set(c, v);
  if (const char* v = getenv("CUMULUS_VALIDATION")) c.validation = std::string(v) == "1";

  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    bool hasValue = false;
    if (auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      hasValue = true;
    }
    if (flag == "--help" || flag == "-h") return makeError(ErrorKind::NotFound, "help");
    if (flag == "--no-cache" || flag == "--validation" || flag == "--quiet") {
      if (hasValue) return makeError(ErrorKind::InvalidArgument, flag + " takes no value");
      if (flag == "--no-cache") c.useCache = false;
      if (flag == "--validation") c.validation = true;
      if (flag == "--quiet") c.quiet = true;
      continue;
    }
    const IntOption* io = nullptr;
    const StringOption* so = nullptr;
    for (const auto& o : intOptions())
      if (flag == o.flag) io = &o;
    for (const auto& o : stringOptions())
      if (flag == o.flag) so = &o;
    if (!io && !so) return makeError(ErrorKind::InvalidArgument, "unknown option '" + args[i] + "'");
    if (!hasValue) {
      if (i + 1 >= args.size()) return makeError(ErrorKind::InvalidArgument, flag + " needs a value");
      value = args[++i];
    }
    if (io) {
      auto n = parseInt(value, io->lo, io->hi);
      if (!n) return badValue(flag, *io, value);
      io->set(c, *n);
    } else {
      if (value.empty()) return makeError(ErrorKind::InvalidArgument, flag + " needs a non-empty value");
      so->set(c, value);
    }
  }
  return c;
}

RendererOptions rendererOptions(const ServerConfig& config) {
  RendererOptions r;
  r.vulkan.validation = config.validation;
  r.vulkan.synchronizationValidation = config.validation;
  r.vulkan.deviceSelector = config.device;
  r.cacheDir = config.cacheDir;
  r.useCache = config.useCache;
  return r;
}

}  // namespace cumulus::service
