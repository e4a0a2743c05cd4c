#include "commands.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <tuple>
#include <cmath>

#include <sys/resource.h>
#include <unistd.h>

#include "atmosphere/reference.hpp"
#include "common/files.hpp"
#include "common/log.hpp"
#include "core/output.hpp"
#include "core/renderer.hpp"
#include "core/work.hpp"
#include "core/version.hpp"
#include "image/exr.hpp"
#include "image/png.hpp"
#include "clouds/reference.hpp"
#include "lut/cloud_lut_gpu.hpp"
#include "lut/cloud_luts.hpp"
#include "shared/cloud_lut_constants.h"

namespace cumulus::cli {
namespace {

const char* kUsage = R"(usage: cumulus <command> [options]

commands:
  info                         list Vulkan devices, the chosen one and why others were rejected
  render [SCENE.json|-]        render a scene (no file: the default scene) to EXR and/or PNG
      -o, --output BASE        output path without extension (default: cumulus-render)
      --format exr|png|both    override output.format
      --timings                print each pass's device time
      --pass-timing auto|timestamps|serial   how (default auto: serial on a CPU device
                               such as lavapipe, whose timestamps misplace compute passes)
      --repeat N               render N times and print median timings (implies --timings)
      --kind K                 frame (default: what camera.kind says), panorama (equirect),
                               cubemap, or sequence: --frames N images BASE_0000.exr ... with
                               clouds.time_s advancing by --time-step S seconds (default 1; may be negative)
      A progress bar is drawn on stderr when it is a terminal (not with --quiet).
  precompute [SCENE.json]      fill the LUT cache: the scene's atmosphere (default: Earth) and
                               the reference particle; prints the time of each table and order
  lut dump NAME -o FILE.exr    write a LUT as an EXR (NAME: transmittance, multiscatter,
                               irradiance, skyview, aerial-inscatter, aerial-transmittance,
                               optical-depth, single-scattering, multiple-scattering); 4D
                               tables are tiled in 2D; per-frame tables use the default
                               scene or --scene FILE
  particle -o BASE             render one homogeneous reference particle through the run-time
                               LUT shading path to BASE.exr (linear float; see README)
      --radius-m R (1) --sigma-t-per-m S (5) --sun X,Y,Z (0,0,1: towards the camera)
      --camera orthographic|perspective (orthographic) --distance-m D (4 R)
      --vfov-deg F (35, perspective) --extent-m E (2.4 R, orthographic image height)
      --size W[xH] (256) --phase hg|cs (hg) --g-sun G (0.9) --g-gather G (0.7)
      --components             also BASE.single.exr and BASE.multiple.exr
  reference [SCENE.json|-]     a Monte Carlo reference of the scene's clouds (CPU, every order of
                               scattering): the same particles, lit by the sun alone in a vacuum
                               (no air, sky or ground), to BASE.exr (radiance, linear float);
                               compare with the scene rendered with atmosphere densities and
                               ground albedo 0 (see README)
      -o, --output BASE (cumulus-reference) --spp N (16) --size WxH (the scene's output size)
      --sample-seed N (1)      the random sequences' seed (the weather's is the scene's): another
                               seed, an independent estimate of the same image
      --homogeneous            particles as homogeneous ellipsoids (extinction x the mean chord
                               density, as the sun depth map takes them) instead of the
                               reference particle's density
      --billows                the particles' outlines broken into billows, as the shading
                               draws them (solids: see README); not with --homogeneous
      --components             also BASE.single.exr and BASE.multiple.exr
  bench [SCENE...]             render named scenes (sky, clouds, sparse, overcast; default: sky
                               clouds) after a warm-up, print per-pass and whole-frame medians
      --repeat N (7) --size WxH (1280x720; a cube map or panorama uses W only)
      --pass-timing auto|timestamps|serial (auto), as for render
      --set PATH=VALUE[,...]   override request fields of every scene, e.g.
                               --set clouds.blending=alpha,clouds.quality=draft
  version                      print the renderer version

common options:
  --device SELECTOR            device index or name substring (also $CUMULUS_DEVICE)
  --cache-dir DIR              LUT cache directory (also $CUMULUS_CACHE_DIR; default
                               $XDG_CACHE_HOME/cumulus or ~/.cache/cumulus)
  --no-cache                   neither read nor write the LUT cache
  --validation                 enable the Khronos validation layer (also $CUMULUS_VALIDATION=1)
  --quiet                      only errors on stderr
)";

struct Options {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;  // --key value
  std::vector<std::string> flags;             // --flag
  bool has(const std::string& f) const { return std::find(flags.begin(), flags.end(), f) != flags.end(); }
  std::optional<std::string> get(const std::string& k) const {
    auto it = values.find(k);
    if (it == values.end()) return std::nullopt;
    return it->second;
  }
};

const std::vector<std::string> kValueOptions = {"--output", "--format", "--repeat", "--device", "--cache-dir", "--scene",
                                               "--radius-m", "--sigma-t-per-m", "--sun", "--camera", "--distance-m",
                                               "--vfov-deg", "--extent-m", "--size", "--phase", "--g-sun", "--g-gather", "--set",
                                               "--kind", "--frames", "--time-step", "--pass-timing", "--spp", "--sample-seed"};
const std::vector<std::string> kFlagOptions = {"--timings",    "--no-cache",    "--validation", "--quiet",
                                               "--help",       "--components",  "--homogeneous", "--billows"};

Result<Options> parseOptions(const std::vector<std::string>& args, size_t first) {
  Options o;
  for (size_t i = first; i < args.size(); ++i) {
    std::string a = args[i];
    if (a == "-o") a = "--output";
    if (a == "-h") a = "--help";
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      if (auto eq = a.find('='); eq != std::string::npos) {
        o.values[a.substr(0, eq)] = a.substr(eq + 1);
        if (std::find(kValueOptions.begin(), kValueOptions.end(), a.substr(0, eq)) == kValueOptions.end())
          return makeError(ErrorKind::InvalidArgument, "unknown option " + a.substr(0, eq));
        continue;
      }
      if (std::find(kValueOptions.begin(), kValueOptions.end(), a) != kValueOptions.end()) {
        if (i + 1 >= args.size()) return makeError(ErrorKind::InvalidArgument, a + " needs a value");
        o.values[a] = args[++i];
      } else if (std::find(kFlagOptions.begin(), kFlagOptions.end(), a) != kFlagOptions.end()) {
        o.flags.push_back(a);
      } else {
        return makeError(ErrorKind::InvalidArgument, "unknown option " + a);
      }
    } else {
      o.positional.push_back(a);
    }
  }
  return o;
}

int fail(const Error& e) {
  std::fprintf(stderr, "cumulus: error: %s\n", e.message.c_str());
  return e.kind == ErrorKind::InvalidArgument ? kExitUsage : kExitFailure;
}

int usageError(const std::string& message) {
  std::fprintf(stderr, "cumulus: %s\n\n%s", message.c_str(), kUsage);
  return kExitUsage;
}

Result<RenderRequest> loadRequest(const std::optional<std::string>& path) {
  std::string text = "{}";
  std::string source = "the default scene";
  if (path && *path == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
    source = "standard input";
  } else if (path) {
    CUMULUS_ASSIGN(text, readFileText(*path));
    source = *path;
  }
  ParseOutcome parsed = parseRequest(text);
  if (!parsed.ok()) return makeError(ErrorKind::InvalidArgument, "invalid scene in " + source + ":\n  " +
                                                                     [&] {
                                                                       std::string d = parsed.describe();
                                                                       for (size_t p = 0; (p = d.find('\n', p)) != std::string::npos; p += 3)
                                                                         d.replace(p, 1, "\n  ");
                                                                       return d;
                                                                     }());
  return parsed.request;
}

RendererOptions rendererOptions(const Options& o) {
  RendererOptions r;
  r.vulkan.validation = o.has("--validation");
  r.vulkan.synchronizationValidation = r.vulkan.validation;
  if (auto d = o.get("--device")) r.vulkan.deviceSelector = *d;
  if (auto c = o.get("--cache-dir")) r.cacheDir = *c;
  r.useCache = !o.has("--no-cache");
  return r;
}

// --pass-timing of render and bench: "auto" (and no option) leave the choice to the renderer.
Result<std::optional<vk::PassTiming>> passTimingOption(const Options& o) {
  const auto v = o.get("--pass-timing");
  if (!v || *v == "auto") return std::optional<vk::PassTiming>();
  auto t = vk::parsePassTiming(*v);
  if (!t) return makeError(ErrorKind::InvalidArgument, "--pass-timing must be auto, timestamps or serial, got '" + *v + "'");
  return std::optional<vk::PassTiming>(*t);
}

void printPasses(const std::vector<vk::PassTime>& passes) {
  double total = 0;
  for (const auto& p : passes) {
    std::printf("  %-28s %9.3f ms\n", p.name.c_str(), p.ms);
    total += p.ms;
  }
  std::printf("  %-28s %9.3f ms\n", "total (device)", total);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A one-line progress bar on stderr, redrawn in place; only on a terminal.
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled && isatty(fileno(stderr))) {}
  ~ProgressBar() { finish(); }
  void update(int done, int total) {
    if (!enabled_ || total <= 1) return;
    const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double fraction = double(done) / double(total);
    constexpr int kWidth = 30;
    const int filled = int(fraction * kWidth + 0.5);
    std::string bar(size_t(filled), '#');
    bar.resize(kWidth, '.');
    const double left_s = done > 0 ? elapsed_s * (total - done) / done : 0.0;
    std::fprintf(stderr, "\r[%s] %3.0f%%  %d/%d steps  %.1f s elapsed, ~%.1f s left ", bar.c_str(), 100.0 * fraction,
                 done, total, elapsed_s, left_s);
    std::fflush(stderr);
    drawn_ = true;
  }
  void finish() {
    if (drawn_) std::fputc('\n', stderr);
    drawn_ = false;
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

int cmdInfo(const Options& o) {
  RendererOptions ro = rendererOptions(o);
  auto ctx = vk::Context::create(ro.vulkan);
  if (!ctx) return fail(ctx.error());
  std::printf("cumulus %s\n\nVulkan devices:\n", kVersion);
  for (const auto& r : (*ctx)->deviceReports()) {
    std::printf("  [%u] %s (%s, Vulkan %s, %s)%s\n", r.index, r.name.c_str(), r.type.c_str(), r.apiVersion.c_str(),
                r.driver.c_str(), r.chosen ? "  <- chosen" : "");
    for (const auto& why : r.rejections) std::printf("        not used: %s\n", why.c_str());
    for (const auto& e : r.optionalExtensions) std::printf("        optional: %s\n", e.c_str());
  }
  const auto& props = (*ctx)->properties();
  std::printf("\nchosen device limits:\n  timestamp period      %.3f ns\n  max image 2D / 3D     %u / %u\n"
              "  max compute groups    %u x %u x %u\n  validation layer      %s\n",
              double(props.limits.timestampPeriod), props.limits.maxImageDimension2D, props.limits.maxImageDimension3D,
              props.limits.maxComputeWorkGroupCount[0], props.limits.maxComputeWorkGroupCount[1],
              props.limits.maxComputeWorkGroupCount[2], (*ctx)->validationEnabled() ? "on" : "off");
  std::printf("\nrequirements checked on every device:\n");
  for (const auto& r : vk::deviceRequirements()) std::printf("  %-45s %s\n", r.what, r.why);
  return kExitOk;
}

// Per-pass and whole-render times over repeated renders of one request.
struct Timing {
  std::vector<std::string> order;                      // passes in recording order
  std::map<std::string, std::vector<double>> passMs;  // device time per pass, per render
  std::vector<double> wallMs;                          // whole renders, the one-off precompute excluded
  std::vector<double> cpuMs;                           // the process's CPU time over each of those renders
};

// CPU time this process has used, all its threads (the device's too, on a CPU device such as
// lavapipe), user and system, in milliseconds. On a shared machine the wall time of a render
// also holds the time other work kept its threads waiting; the CPU time mostly does not, so
// ratios of it between two builds hold better from one run to the next.
double processCpuMs() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0.0;
  auto ms = [](const timeval& t) { return double(t.tv_sec) * 1e3 + double(t.tv_usec) * 1e-3; };
  return ms(u.ru_utime) + ms(u.ru_stime);
}

Timing timeRenders(Renderer& renderer, const RenderRequest& request, int repeat, Result<RenderOutput>* last,
                   bool progress = false) {
  Timing t;
  for (int i = 0; i < repeat; ++i) {
    ProgressBar bar(progress);
    const double cpuStart = processCpuMs();
    *last = renderer.render(request, [&](int done, int total) {
      bar.update(done, total);
      return true;
    });
    bar.finish();
    if (!last->ok()) return t;
    const RenderOutput& out = last->value();
    if (out.precompute.computed)
      std::fprintf(stderr, "cumulus: computed the atmosphere tables in %.0f ms%s\n", out.precompute.wall_ms,
                   renderer.cache() ? (" (cached in " + renderer.cache()->dir().string() + ")").c_str() : "");
    else {
      t.wallMs.push_back(out.wall_ms);
      t.cpuMs.push_back(processCpuMs() - cpuStart);
    }
    for (const auto& p : out.passes) {
      if (!t.passMs.count(p.name)) t.order.push_back(p.name);
      t.passMs[p.name].push_back(p.ms);
    }
  }
  return t;
}

void printTiming(const Timing& t, const RenderRequest& request, int repeat, const Renderer& renderer) {
  std::printf("time per pass (median of %d render%s, %ux%u, %s, %s pass timing):\n", repeat, repeat > 1 ? "s" : "",
              request.output.width, request.output.height, renderer.context().chosenDevice().name.c_str(),
              vk::toString(renderer.passTiming()));
  // Device passes, then the host's phases ("cpu.*") and the host's view of the whole
  // submission ("wall.device"; serial: every pass's submission and the frame's own), which the
  // device passes add up to.
  double deviceMs = 0;
  for (const auto& name : t.order) {
    const double m = median(t.passMs.at(name));
    if (name.rfind("cpu.", 0) == 0 || name.rfind("wall.", 0) == 0) continue;
    deviceMs += m;
    std::printf("  %-28s %9.3f ms\n", name.c_str(), m);
  }
  std::printf("  %-28s %9.3f ms\n", "sum of device passes", deviceMs);
  for (const auto& name : t.order)
    if (name.rfind("cpu.", 0) == 0 || name.rfind("wall.", 0) == 0)
      std::printf("  %-28s %9.3f ms\n", name.c_str(), median(t.passMs.at(name)));
  if (!t.wallMs.empty()) std::printf("  %-28s %9.3f ms\n", "whole render (wall, median)", median(t.wallMs));
  if (!t.cpuMs.empty()) std::printf("  %-28s %9.3f ms\n", "whole render (CPU, median)", median(t.cpuMs));
}

// Named benchmark scenes: the clear sky and the cloud layer at several coverages.
const std::map<std::string, std::string> kBenchScenes = {
    {"sky", R"({"clouds":{"coverage":0}})"},
    {"clouds", R"({"camera":{"pitch_deg":10},"sun":{"elevation_deg":45,"azimuth_deg":150},"clouds":{"coverage":0.5}})"},
    {"sparse", R"({"camera":{"pitch_deg":10},"sun":{"elevation_deg":45,"azimuth_deg":150},"clouds":{"coverage":0.2}})"},
    {"overcast", R"({"camera":{"pitch_deg":10},"sun":{"elevation_deg":45,"azimuth_deg":150},"clouds":{"coverage":0.9}})"},
};

// Applies "a.b=value,c=value" to a request body; a value that is not JSON is a string.
Result<nlohmann::json> applyOverrides(nlohmann::json body, const std::string& overrides) {
  std::stringstream list(overrides);
  std::string item;
  while (std::getline(list, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      return makeError(ErrorKind::InvalidArgument, "--set expects PATH=VALUE, got '" + item + "'");
    nlohmann::json* node = &body;
    std::stringstream path(item.substr(0, eq));
    std::string key;
    while (std::getline(path, key, '.')) {
      if (!node->is_object()) return makeError(ErrorKind::InvalidArgument, "--set: '" + item.substr(0, eq) + "' is not an object path");
      node = &(*node)[key];
    }
    const std::string value = item.substr(eq + 1);
    nlohmann::json parsed = nlohmann::json::parse(value, nullptr, false);
    *node = parsed.is_discarded() ? nlohmann::json(value) : parsed;
  }
  return body;
}

int cmdBench(const Options& o) {
  int repeat = 7, width = 1280, height = 720;
  if (auto r = o.get("--repeat")) {
    repeat = std::atoi(r->c_str());
    if (repeat < 2 || repeat > 1000) return usageError("--repeat must be an integer in [2, 1000]");
  }
  if (auto v = o.get("--size")) {
    char tail;
    if (std::sscanf(v->c_str(), "%dx%d%c", &width, &height, &tail) != 2 || width < 16 || height < 16 || width > 8192 ||
        height > 8192)
      return usageError("--size must be WxH with 16..8192 pixels per side, got '" + *v + "'");
  }
  std::vector<std::string> names = o.positional;
  if (names.empty()) names = {"sky", "clouds"};
  for (const auto& n : names)
    if (!kBenchScenes.count(n)) return usageError("unknown bench scene '" + n + "' (sky, clouds, sparse, overcast)");
  auto timing = passTimingOption(o);
  if (!timing) return usageError(timing.error().message);
  RendererOptions ro = rendererOptions(o);
  ro.passTiming = *timing;
  auto renderer = Renderer::create(ro);
  if (!renderer) return fail(renderer.error());
  for (const auto& n : names) {
    nlohmann::json body = nlohmann::json::parse(kBenchScenes.at(n));
    if (auto set = o.get("--set")) {
      auto b = applyOverrides(std::move(body), *set);
      if (!b) return usageError(b.error().message);
      body = std::move(b).value();
    }
    // --size is the image's; an environment map's height follows from its width.
    body["output"]["width"] = width;
    const bool perspective = !body.contains("camera") || !body["camera"].contains("kind") || body["camera"]["kind"] == "perspective";
    if (perspective) body["output"]["height"] = height;
    ParseOutcome parsed = parseRequest(body);
    if (!parsed.ok()) return usageError("--set or --size makes an invalid request:\n" + parsed.describe());
    // One warm-up render: shader compilation and table loading are not the frame's cost.
    Result<RenderOutput> out = (*renderer)->render(parsed.request);
    if (!out) return fail(out.error());
    const Timing t = timeRenders(**renderer, parsed.request, repeat, &out);
    if (!out) return fail(out.error());
    std::printf("scene %s (%zu particles):\n", n.c_str(), (*renderer)->lastParticleCount());
    printTiming(t, parsed.request, repeat, **renderer);
  }
  return kExitOk;
}

// Encodes an image in the formats the request asks for and writes BASE.exr / BASE.png.
Status writeOutputs(const RenderRequest& request, const image::FloatImage& image, const std::string& base) {
  // encodeOutput is what the HTTP service sends, so a file and a response are the same bytes.
  const auto& fmt = request.output.format;
  for (OutputFormat format : {OutputFormat::Exr, OutputFormat::Png}) {
    if (fmt != "both" && fmt != toString(format)) continue;
    const std::string path = base + "." + toString(format);
    CUMULUS_ASSIGN(auto bytes, encodeOutput(request, image, format));
    CUMULUS_TRY(writeFileAtomic(path, bytes));
    std::printf("wrote %s\n", std::filesystem::absolute(path).string().c_str());
  }
  return {};
}

// An integer option in [lo, hi]: an error message naming it, or nothing (out left as it was when absent).
std::optional<std::string> integerOption(const Options& o, const std::string& name, int lo, int hi, int& out) {
  auto v = o.get(name);
  if (!v) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long n = std::strtol(v->c_str(), &end, 10);
  if (end == v->c_str() || *end != '\0' || errno == ERANGE || n < lo || n > hi)
    return name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  out = int(n);
  return std::nullopt;
}

int cmdRender(const Options& o) {
  if (o.positional.size() > 1) return usageError("render takes at most one scene file");
  auto request = loadRequest(o.positional.empty() ? std::nullopt : std::optional<std::string>(o.positional[0]));
  if (!request) return fail(request.error());
  if (auto f = o.get("--format")) {
    if (*f != "exr" && *f != "png" && *f != "both") return usageError("--format must be exr, png or both");
    request->output.format = *f;
  }
  int repeat = 1;
  if (auto err = integerOption(o, "--repeat", 1, 1000, repeat)) return usageError(*err);
  WorkKind kind = WorkKind::Frame;
  if (auto k = o.get("--kind")) {
    auto parsed = parseWorkKind(*k);
    if (!parsed) return usageError("--" + parsed.error().message);
    kind = *parsed;
  }
  int frames = 1;
  double timeStep_s = 1.0;
  if (auto f = o.get("--frames")) {
    char tail;
    if (kind != WorkKind::Sequence) return usageError("--frames is for --kind sequence");
    long long n = 0;
    if (std::sscanf(f->c_str(), "%lld%c", &n, &tail) != 1) return usageError("--frames must be an integer");
    frames = int(std::clamp<long long>(n, 0, kMaxSequenceFrames + 1));  // out of range either way: planWork names it
  }
  if (auto t = o.get("--time-step")) {
    char tail;
    if (kind != WorkKind::Sequence) return usageError("--time-step is for --kind sequence");
    if (std::sscanf(t->c_str(), "%lf%c", &timeStep_s, &tail) != 1) return usageError("--time-step must be a number");
  }
  auto plan = planWork(kind, *request, frames, timeStep_s);
  if (!plan) return usageError(plan.error().message);
  const bool sequence = kind == WorkKind::Sequence;
  if (repeat > 1 && sequence) return usageError("--repeat is for a single image, not a sequence");
  const bool timings = o.has("--timings") || repeat > 1;
  const std::string base = o.get("--output").value_or("cumulus-render");
  auto passTiming = passTimingOption(o);
  if (!passTiming) return usageError(passTiming.error().message);
  RendererOptions ro = rendererOptions(o);
  // Without a timing report the passes are timed the way that costs the frame nothing.
  ro.passTiming = timings || o.has("--pass-timing") ? *passTiming : std::optional(vk::PassTiming::Timestamps);

  auto renderer = Renderer::create(ro);
  if (!renderer) return fail(renderer.error());
  if (!sequence) {
    Result<RenderOutput> out = makeError(ErrorKind::Internal, "no render");
    const Timing timing = timeRenders(**renderer, plan->base, repeat, &out, !o.has("--quiet"));
    if (!out) return fail(out.error());
    if (timings) printTiming(timing, plan->base, repeat, **renderer);
    if (auto s = writeOutputs(plan->base, out->image, base); !s) return fail(s.error());
    return kExitOk;
  }
  // A sequence: each frame is written as soon as it is rendered, BASE_0000 first.
  const int steps = Renderer::renderSteps(plan->base);
  const int total = plan->frames * steps;
  ProgressBar bar(!o.has("--quiet"));
  for (int i = 0; i < plan->frames; ++i) {
    const RenderRequest frameRequest = plan->frame(i);
    auto out = (*renderer)->render(frameRequest, [&](int done, int) {
      bar.update(i * steps + done, total);
      return true;
    });
    bar.finish();  // before any message below, so it does not land on the bar's line
    if (!out) return fail(out.error().withContext("frame " + std::to_string(i)));
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "_%04d", i);
    if (auto s = writeOutputs(frameRequest, out->image, base + suffix); !s) return fail(s.error());
  }
  return kExitOk;
}

int cmdPrecompute(const Options& o) {
  if (o.has("--no-cache")) return usageError("precompute fills the cache; --no-cache makes no sense here");
  if (o.positional.size() > 1) return usageError("precompute takes at most one scene file");
  auto request = loadRequest(o.positional.empty() ? std::nullopt : std::optional<std::string>(o.positional[0]));
  if (!request) return fail(request.error());
  auto renderer = Renderer::create(rendererOptions(o));
  if (!renderer) return fail(renderer.error());
  const std::string dir = (*renderer)->cache()->dir().string();
  std::printf("LUT cache: %s\n", dir.c_str());
  auto report = (*renderer)->precompute(request->atmosphere);
  if (!report) return fail(report.error());
  if (report->computed) {
    std::printf("atmosphere tables: computed in %.1f ms (wall)\n", report->wall_ms);
    printPasses(report->passes);
  } else {
    std::printf("atmosphere tables: already cached (loaded in %.1f ms)\n", report->wall_ms);
  }
  lut::CloudLutReport cloud;
  auto tables = (*renderer)->cloudLuts(&cloud);
  if (!tables) return fail(tables.error());
  if (!cloud.computed) {
    std::printf("reference-particle tables: already cached (loaded in %.1f ms)\n", cloud.wall_ms);
    return kExitOk;
  }
  std::printf("reference-particle tables: computed in %.1f ms (wall, 2 cores)\n", cloud.wall_ms);
  std::printf("  %-28s %9.1f ms\n", "density volume", cloud.density_ms);
  std::printf("  %-28s %9.1f ms\n", "optical depth", cloud.opticalDepth_ms);
  std::printf("  %-28s %9.1f ms\n", "single + multiple scattering", cloud.scattering_ms);
  for (const auto& level : cloud.scattering.levels) {
    std::printf("    optical radius %6.2f: %8.1f ms, orders 2..%zu", level.opticalRadius, level.total_ms, level.order_ms.size() + 1);
    if (level.tailRatio > 0) std::printf(" + geometric tail (ratio %.4f)", level.tailRatio);
    std::printf("\n      per order (from 2):");
    for (double ms : level.order_ms) std::printf(" %.0f", ms);
    std::printf(" ms\n");
  }
  return kExitOk;
}

// Lays out a 4D table as a 2D image: tile (i2, i3) at (i2 * n0, i3 * n1), texel (i0, i1) inside.
template <class Texel>
image::FloatImage tile4d(glm::ivec4 n, Texel texel) {
  image::FloatImage out(n.x * n.z, n.y * n.w);
  for (int i3 = 0; i3 < n.w; ++i3)
    for (int i2 = 0; i2 < n.z; ++i2)
      for (int i1 = 0; i1 < n.y; ++i1)
        for (int i0 = 0; i0 < n.x; ++i0) {
          const glm::vec3 v = texel(i0, i1, i2, i3);
          float* d = out.pixel(i2 * n.x + i0, i3 * n.y + i1);
          d[0] = v.x;
          d[1] = v.y;
          d[2] = v.z;
          d[3] = 1.0f;
        }
  return out;
}

int cmdCloudLutDump(const Options& o, const std::string& name, const std::string& outPath) {
  auto renderer = Renderer::create(rendererOptions(o));
  if (!renderer) return fail(renderer.error());
  auto tables = (*renderer)->cloudLuts();
  if (!tables) return fail(tables.error());
  const lut::CloudLutTables& t = **tables;
  image::FloatImage img;
  image::Attributes attrs = {{"cumulus:renderer", kRendererName}, {"cumulus:lut", name}};
  if (name == "optical-depth") {
    const auto& od = t.opticalDepth;
    img = tile4d(od.size, [&](int a, int b, int c, int d) {
      const glm::vec2 v = od.texels[od.index(a, b, c, d)];
      return glm::vec3(v.x, v.y, 0.0f);
    });
    attrs["cumulus:lut_parameterisation"] =
        "4D (a: start zenith from +Y [0,pi], b: start azimuth [0,2pi), c: ray angle from the inward normal [0,pi/2], "
        "d: ray azimuth in the tangent frame [0,2pi)), cell-centred; tile (c, d) at (c*na, d*nb); "
        "R: mean density along the chord, G: fraction of the chord before the first sample denser than " +
        std::to_string(OD_DENSE_THRESHOLD);
    attrs["cumulus:lut_size"] = std::to_string(od.size.x) + "x" + std::to_string(od.size.y) + "x" +
                                std::to_string(od.size.z) + "x" + std::to_string(od.size.w);
  } else {
    const auto& sc = t.scattering;
    const bool single = name == "single-scattering";
    img = tile4d(sc.size, [&](int a, int b, int c, int d) {
      const float v = (single ? sc.single : sc.multiple)[sc.index(a, b, c, d)];
      return glm::vec3(v);
    });
    attrs["cumulus:lut_parameterisation"] =
        "4D (start zenith from the light [0,pi], view azimuth [0,pi], view angle from the inward normal [0,pi/2], "
        "density level: optical radius 0.25 * 2^level), cell-centred; tile (view zenith, level); radiance per unit "
        "sun irradiance leaving the start point towards the camera" +
        std::string(single ? ", without the phase function (applied at run time)" : ", scattering orders >= 2");
    attrs["cumulus:lut_size"] = std::to_string(sc.size.x) + "x" + std::to_string(sc.size.y) + "x" +
                                std::to_string(sc.size.z) + "x" + std::to_string(sc.size.w);
  }
  if (auto s = image::writeExr(outPath, img, image::ExrPixelType::Float, attrs); !s) return fail(s.error());
  std::printf("wrote %s (%s)\n", std::filesystem::absolute(outPath).string().c_str(), name.c_str());
  return kExitOk;
}

int cmdLutDump(const Options& o) {
  if (o.positional.size() != 2 || o.positional[0] != "dump") return usageError("usage: cumulus lut dump NAME -o FILE.exr");
  const std::string name = o.positional[1];
  auto outPath = o.get("--output");
  if (!outPath) return usageError("lut dump needs -o FILE.exr");
  using atmosphere::Atmosphere;
  using Getter = const vk::Image& (Atmosphere::*)() const;
  static const std::map<std::string, std::pair<Getter, std::string>> kTables = {
      {"transmittance", {&Atmosphere::transmittance, "x: view zenith cosine mu (Bruneton mapping), y: radius (sqrt mapping)"}},
      {"multiscatter", {&Atmosphere::multiscatter, "x: sun zenith cosine in [-1,1], y: altitude in [0, top]; per unit sun irradiance"}},
      {"irradiance", {&Atmosphere::irradiance, "x: sun zenith cosine in [-1,1], y: altitude in [0, top]; W m^-2 nm^-1"}},
      {"skyview", {&Atmosphere::skyView, "x: azimuth from the sun 0..pi, y: zenith (row 0 = nadir, horizon between the halves)"}},
      {"aerial-inscatter", {&Atmosphere::aerialInscatter, "slices tiled left to right: x,y screen cells, slice k at (k+1)/D of the max distance"}},
      {"aerial-transmittance", {&Atmosphere::aerialTransmittance, "slices tiled left to right, as aerial-inscatter"}},
  };
  if (name == "optical-depth" || name == "single-scattering" || name == "multiple-scattering")
    return cmdCloudLutDump(o, name, *outPath);
  auto it = kTables.find(name);
  if (it == kTables.end()) return usageError("unknown LUT '" + name + "'");
  auto request = loadRequest(o.get("--scene"));
  if (!request) return fail(request.error());
  auto renderer = Renderer::create(rendererOptions(o));
  if (!renderer) return fail(renderer.error());
  auto& atm = (*renderer)->atmosphere();
  // A render prepares the precomputed tables and fills the per-frame ones for the scene.
  request->output.width = std::min(request->output.width, 64);
  request->output.height = std::min(request->output.height, 36);
  // The atmosphere's tables do not depend on the clouds; without them the render needs no
  // reference-particle tables (40 s cold). The header keeps the scene as given.
  RenderRequest clear = *request;
  clear.clouds.coverage = 0.0;
  if (auto r = (*renderer)->render(clear); !r) return fail(r.error());
  auto& ctx = (*renderer)->context();
  if (name.rfind("aerial", 0) == 0) {
    if (auto s = ctx.submitAndWait([&](VkCommandBuffer cmd) { atm.recordAerial(cmd, nullptr); }); !s) return fail(s.error());
  }
  const vk::Image& img = (atm.*(it->second.first))();
  auto bytes = img.readback(ctx);
  if (!bytes) return fail(bytes.error());
  const auto e = img.extent();
  // A 3D table is written with its slices side by side.
  image::FloatImage out(int(e.width * e.depth), int(e.height));
  const float* src = reinterpret_cast<const float*>(bytes->data());
  for (uint32_t z = 0; z < e.depth; ++z)
    for (uint32_t y = 0; y < e.height; ++y)
      for (uint32_t x = 0; x < e.width; ++x) {
        const float* s = src + 4 * ((size_t(z) * e.height + y) * e.width + x);
        float* d = out.pixel(int(z * e.width + x), int(y));
        d[0] = s[0];
        d[1] = s[1];
        d[2] = s[2];
        d[3] = 1.0f;
      }
  image::Attributes attrs = outputAttributes(*request);
  attrs["cumulus:lut"] = name;
  attrs["cumulus:lut_size"] = std::to_string(e.width) + "x" + std::to_string(e.height) + "x" + std::to_string(e.depth);
  attrs["cumulus:lut_parameterisation"] = it->second.second;
  if (auto s = image::writeExr(*outPath, out, image::ExrPixelType::Float, attrs); !s) return fail(s.error());
  std::printf("wrote %s (%s, %ux%ux%u)\n", std::filesystem::absolute(*outPath).string().c_str(), name.c_str(), e.width,
              e.height, e.depth);
  return kExitOk;
}

// Parses a number option within [lo, hi]; on error returns the message naming the option.
std::optional<std::string> numberOption(const Options& o, const std::string& name, double lo, double hi, double& out) {
  auto v = o.get(name);
  if (!v) return std::nullopt;
  char* end = nullptr;
  const double d = std::strtod(v->c_str(), &end);
  if (end == v->c_str() || *end != '\0' || !std::isfinite(d) || d < lo || d > hi) {
    std::ostringstream ss;
    ss << name << " must be a number in [" << lo << ", " << hi << "], got '" << *v << "'";
    return ss.str();
  }
  out = d;
  return std::nullopt;
}

// BASE.exr (the total) and, when `single` is given, BASE.single.exr and BASE.multiple.exr, each
// with `attrs` and its component named.
int writeScatteringExrs(const std::string& base, const image::Attributes& attrs, const image::FloatImage& total,
                        const image::FloatImage* single, const image::FloatImage* multiple) {
  auto write = [&](const std::string& path, const image::FloatImage& im, const std::string& what) -> int {
    image::Attributes a = attrs;
    a["cumulus:component"] = what;
    if (auto s = image::writeExr(path, im, image::ExrPixelType::Float, a); !s) return fail(s.error());
    std::printf("wrote %s\n", std::filesystem::absolute(path).string().c_str());
    return kExitOk;
  };
  if (int rc = write(base + ".exr", total, "total"); rc) return rc;
  if (single) {
    if (int rc = write(base + ".single.exr", *single, "single scattering"); rc) return rc;
    if (int rc = write(base + ".multiple.exr", *multiple, "multiple scattering"); rc) return rc;
  }
  return kExitOk;
}

int cmdParticle(const Options& o) {
  if (!o.positional.empty()) return usageError("particle takes no positional arguments");
  auto base = o.get("--output");
  if (!base) return usageError("particle needs -o BASE (writes BASE.exr)");
  double radius = 1.0, sigma = 5.0, distance = -1.0, vfov = 35.0, extent = -1.0, gSun = 0.9, gGather = 0.7;
  for (auto [name, lo, hi, ref] : {std::tuple{"--radius-m", 1e-6, 1e7, &radius}, std::tuple{"--sigma-t-per-m", 0.0, 1e6, &sigma},
                                   std::tuple{"--distance-m", 1e-6, 1e9, &distance}, std::tuple{"--vfov-deg", 1.0, 170.0, &vfov},
                                   std::tuple{"--extent-m", 1e-6, 1e9, &extent}, std::tuple{"--g-sun", -0.99, 0.99, &gSun},
                                   std::tuple{"--g-gather", -0.99, 0.99, &gGather}})
    if (auto err = numberOption(o, name, lo, hi, *ref)) return usageError(*err);
  if (distance < 0) distance = 4.0 * radius;
  if (extent < 0) extent = 2.4 * radius;
  if (distance <= radius) return usageError("--distance-m must put the camera outside the sphere (> --radius-m)");
  glm::dvec3 toSun(0, 0, 1);
  if (auto v = o.get("--sun")) {
    double x, y, z;
    char tail;
    if (std::sscanf(v->c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) != 3 || glm::length(glm::dvec3(x, y, z)) < 1e-9)
      return usageError("--sun must be a non-zero direction X,Y,Z, got '" + *v + "'");
    toSun = glm::normalize(glm::dvec3(x, y, z));
  }
  const std::string camera = o.get("--camera").value_or("orthographic");
  if (camera != "orthographic" && camera != "perspective") return usageError("--camera must be orthographic or perspective");
  int width = 256, height = 256;
  if (auto v = o.get("--size")) {
    char tail;
    int n = std::sscanf(v->c_str(), "%dx%d%c", &width, &height, &tail);
    if (n == 1) height = width;
    if ((n != 1 && n != 2) || width < 1 || height < 1 || width > 8192 || height > 8192)
      return usageError("--size must be W or WxH with 1..8192 pixels per side, got '" + *v + "'");
  }
  lut::CloudLutSettings settings;
  const std::string phaseName = o.get("--phase").value_or("hg");
  if (phaseName != "hg" && phaseName != "cs") return usageError("--phase must be hg (Henyey-Greenstein) or cs (Cornette-Shanks)");
  settings.scattering.phase = phaseName == "cs" ? lut::PhaseModel::CornetteShanks : lut::PhaseModel::HenyeyGreenstein;
  settings.scattering.gSun = gSun;
  settings.scattering.gGather = gGather;

  auto renderer = Renderer::create(rendererOptions(o));
  if (!renderer) return fail(renderer.error());
  lut::CloudLutReport report;
  auto tables = (*renderer)->cloudLuts(settings, &report);
  if (!tables) return fail(tables.error());
  if (report.computed) std::fprintf(stderr, "cumulus: computed the reference-particle tables in %.1f s\n", report.wall_ms / 1000);
  auto textures = lut::CloudLutTextures::create((*renderer)->context(), **tables);
  if (!textures) return fail(textures.error());

  lut::gpu::ParticleRenderParams p{};
  const bool perspective = camera == "perspective";
  p.cameraPosition_m = glm::vec4(0.0f, 0.0f, float(distance), perspective ? 1.0f : 0.0f);
  p.cameraForward = glm::vec4(0, 0, -1, 0);
  p.cameraRight = glm::vec4(1, 0, 0, 0);
  p.cameraUp = glm::vec4(0, 1, 0, 0);
  const double aspect = double(width) / height;
  if (perspective) {
    const double t = std::tan(vfov * 3.14159265358979323846 / 360.0);
    p.projection = glm::vec4(float(t * aspect), float(t), float(width), float(height));
  } else {
    p.projection = glm::vec4(float(0.5 * extent * aspect), float(0.5 * extent), float(width), float(height));
  }
  p.sphere = glm::vec4(0, 0, 0, float(radius));
  p.medium = glm::vec4(float(sigma), float(gSun), phaseName == "cs" ? 1.0f : 0.0f, float((*tables)->scattering.minOpticalRadius));
  p.toSun = glm::vec4(glm::vec3(toSun), 0.0f);
  p.scatSize = glm::vec4((*tables)->scattering.size);
  auto img = lut::renderParticle((*renderer)->context(), *textures, p);
  if (!img) return fail(img.error());

  std::ostringstream desc;
  desc << "sphere radius_m " << radius << " sigma_t_per_m " << sigma << " albedo 1; sun towards (" << toSun.x << ", "
       << toSun.y << ", " << toSun.z << ") irradiance 1; " << camera << " camera at (0, 0, " << distance
       << ") looking -Z, up +Y; phase " << phaseName << " g_sun " << gSun << " g_gather " << gGather
       << "; values: radiance per unit sun irradiance (sr^-1), alpha = opacity";
  const image::Attributes attrs = {{"cumulus:renderer", kRendererName}, {"cumulus:particle", desc.str()}};
  return writeScatteringExrs(*base, attrs, img->total, o.has("--components") ? &img->single : nullptr, &img->multiple);
}

int cmdReference(const Options& o) {
  if (o.positional.size() > 1) return usageError("reference takes at most one scene file");
  auto request = loadRequest(o.positional.empty() ? std::nullopt : std::optional<std::string>(o.positional[0]));
  if (!request) return fail(request.error());
  int spp = 16, sampleSeed = 1;
  if (auto err = integerOption(o, "--spp", 1, 65536, spp)) return usageError(*err);
  if (auto err = integerOption(o, "--sample-seed", 0, std::numeric_limits<int>::max(), sampleSeed)) return usageError(*err);
  if (auto v = o.get("--size")) {
    int w = 0, h = 0;
    char tail;
    if (std::sscanf(v->c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 || w > 16384 || h > 16384)
      return usageError("--size must be WxH with 1..16384 pixels per side, got '" + *v + "'");
    request->output.width = w;
    request->output.height = h;
  }
  const std::string base = o.get("--output").value_or("cumulus-reference");
  clouds::FieldReferenceSettings settings;
  settings.samplesPerPixel = spp;
  settings.seed = uint64_t(sampleSeed);
  const bool homogeneous = o.has("--homogeneous");
  if (homogeneous && o.has("--billows"))
    return usageError("--billows needs the reference particle's density: not with --homogeneous");
  settings.billows = o.has("--billows");
  const lut::DensityVolume volume = homogeneous ? lut::DensityVolume{} : lut::makeDensityVolume(lut::CloudLutSettings{}.particle);
  if (!homogeneous) settings.density = &volume;
  const bool progress = !o.has("--quiet") && isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  auto reference = Renderer::cloudReference(*request, settings, [&](int rows) {
    if (progress) std::fprintf(stderr, "\rcumulus: reference %3d %%", int(100.0 * rows / request->output.height));
  });
  if (!reference) return fail(reference.error());
  const clouds::FieldReferenceImage& img = reference.value();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (progress) std::fprintf(stderr, "\n");
  if (!o.has("--quiet"))
    std::fprintf(stderr, "cumulus: %zu particles, %llu paths (%.1f scatterings each, %llu cut short) in %.1f s\n", img.particles,
                 (unsigned long long)img.paths, img.paths ? double(img.scatterings) / double(img.paths) : 0.0,
                 (unsigned long long)img.truncatedPaths, seconds);
  // Radiance: per unit irradiance times the sun's, per channel (the renderer's sunlight above the air).
  double sun[3];
  for (int c = 0; c < 3; ++c) sun[c] = atmosphere::kSolarIrradiance[c] * request->atmosphere.solarIrradianceScale;
  auto image = [&](const std::vector<float>* a, const std::vector<float>* b) {
    image::FloatImage im(img.width, img.height);
    for (size_t i = 0; i < im.pixelCount(); ++i) {
      const double v = double((*a)[i]) + (b ? double((*b)[i]) : 0.0);
      for (int c = 0; c < 3; ++c) im.rgba[4 * i + c] = float(v * sun[c]);
      im.rgba[4 * i + 3] = 1.0f;
    }
    return im;
  };
  std::ostringstream desc;
  desc << (homogeneous ? "homogeneous ellipsoids" : "reference particle density") << (settings.billows ? ", billowed outlines" : "")
       << "; " << spp
       << " samples per pixel (sample seed " << sampleSeed << "); sun only, in a vacuum; phase Henyey-Greenstein g " << settings.gSun << " (first scattering of sunlight), "
       << settings.gGather << " (later)";
  const image::Attributes attrs = {{"cumulus:renderer", kRendererName}, {"cumulus:reference", desc.str()}};
  const image::FloatImage single = image(&img.single, nullptr), multiple = image(&img.multiple, nullptr);
  return writeScatteringExrs(base, attrs, image(&img.single, &img.multiple), o.has("--components") ? &single : nullptr, &multiple);
}

}  // namespace

int run(const std::vector<std::string>& args) {
  if (args.empty()) return usageError("no command given");
  const std::string cmd = args[0];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  auto opts = parseOptions(args, 1);
  if (!opts) return usageError(opts.error().message);
  if (opts->has("--help")) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  if (opts->has("--quiet")) log::setLevel(log::Level::Error);
  if (cmd == "info") return cmdInfo(*opts);
  if (cmd == "render") return cmdRender(*opts);
  if (cmd == "precompute") return cmdPrecompute(*opts);
  if (cmd == "lut") return cmdLutDump(*opts);
  if (cmd == "particle") return cmdParticle(*opts);
  if (cmd == "reference") return cmdReference(*opts);
  if (cmd == "bench") return cmdBench(*opts);
  if (cmd == "version") {
    std::printf("%s\n", kRendererName);
    return kExitOk;
  }
  return usageError("unknown command '" + cmd + "'");
}

}  // namespace cumulus::cli
