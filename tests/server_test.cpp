// The HTTP render service, tested as its clients see it: a real server on an ephemeral loopback
// port, a real HTTP client (httplib::Client), the validated Vulkan device. Cloud renders use the
// golden tests' LUT cache (fixture test_lut_cache), so no test computes the 40 s tables.
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "common/files.hpp"
#include "core/output.hpp"
#include "core/request.hpp"
#include "core/version.hpp"
#include "gpu_fixture.hpp"
#include "service_fixture.hpp"
#include "image/exr.hpp"
#include "image/png.hpp"
#include "service/server/openapi.hpp"
#include "service/server/server.hpp"

namespace fs = std::filesystem;
using namespace cumulus;
using namespace cumulus::service;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

const std::string& kLutCache = cumulus::test::serviceLutCache();
const std::string kSmallPng = R"({"output":{"width":64,"height":36,"format":"png"}})";

ServerConfig testConfig() { return cumulus::test::serviceConfig(); }
RendererOptions testRenderer() { return cumulus::test::serviceRenderer(); }
using Running = cumulus::test::RunningService;

httplib::Result render(httplib::Client& c, const std::string& body, const std::string& accept = "") {
  httplib::Headers h;
  if (!accept.empty()) h.emplace("Accept", accept);
  return c.Post("/v1/render", h, body, "application/json");
}

json jsonBody(const httplib::Result& r) {
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << r->status << " " << r->body;
  return json::parse(r->body, nullptr, false);
}

std::vector<uint8_t> bytesOf(const std::string& s) { return {s.begin(), s.end()}; }

// Runs the CLI (CUMULUS_CLI_PATH) on `scene` and returns the file it wrote with extension `ext`.
std::vector<uint8_t> cliRender(const std::string& scene, const std::string& ext, const std::string& name) {
  const fs::path dir = fs::path(CUMULUS_TEST_OUT_DIR) / "server" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream(dir / "scene.json") << scene;
  }
  const std::string cmd = std::string(CUMULUS_CLI_PATH) + " render --quiet --cache-dir '" + kLutCache + "' '" +
                          (dir / "scene.json").string() + "' -o '" + (dir / "out").string() + "' > '" +
                          (dir / "log.txt").string() + "' 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto bytes = readFileBytes(dir / ("out." + ext));
  EXPECT_TRUE(bytes.ok()) << (bytes.ok() ? "" : bytes.error().message);
  return bytes.ok() ? *bytes : std::vector<uint8_t>{};
}

size_t residentKiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return size_t(std::stoull(line.substr(6)));
  return 0;
}

// The value of an unlabelled metric, or of the line starting with `series`.
double metric(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  return -1.0;
}

}  // namespace

TEST(Server, HealthzAndReadyzAreJson) {
  Running s;
  auto c = s.client();
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(jsonBody(health)["status"], "alive");
  auto ready = c.Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 200);
  EXPECT_EQ(jsonBody(ready)["status"], "ready");
}

TEST(Server, PngAndExrDecodeAndMatchTheCli) {
  Running s;
  auto c = s.client();
  struct Case {
    std::string name, scene, ext;
  };
  const std::vector<Case> cases = {
      {"png-clear", R"({"sun":{"elevation_deg":12},"output":{"width":64,"height":36,"format":"png"}})", "png"},
      {"exr-clear", R"({"output":{"width":64,"height":36,"format":"exr","exr_pixel":"half"}})", "exr"},
      {"png-clouds",
       R"({"camera":{"pitch_deg":10},"sun":{"elevation_deg":45,"azimuth_deg":150},"clouds":{"coverage":0.5,"quality":"draft"},"output":{"width":64,"height":36,"format":"png","png_bits":16}})",
       "png"},
  };
  for (const auto& k : cases) {
    SCOPED_TRACE(k.name);
    auto r = render(c, k.scene);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), k.ext == "png" ? "image/png" : "image/x-exr");
    EXPECT_EQ(r->get_header_value("X-Cumulus-Version"), kRendererName);
    EXPECT_GT(std::stod(r->get_header_value("X-Render-Time-Ms")), 0.0);
    const auto bytes = bytesOf(r->body);
    if (k.ext == "png") {
      auto png = image::decodePng(bytes);
      ASSERT_TRUE(png.ok()) << png.error().message;
      EXPECT_EQ(png->width, 64);
      EXPECT_EQ(png->height, 36);
    } else {
      auto exr = image::decodeExr(bytes);
      ASSERT_TRUE(exr.ok()) << exr.error().message;
      EXPECT_EQ(exr->width, 64);
      EXPECT_EQ(exr->height, 36);
    }
    EXPECT_TRUE(bytes == cliRender(k.scene, k.ext, k.name)) << "the service and the CLI disagree on " << k.name;
  }
}

TEST(Server, SameRequestSameBytesEtagAndNotModified) {
  Running s;
  auto c = s.client();
  auto a = render(c, kSmallPng);
  // The same scene spelled differently: other key order, defaults written out, -0.
  auto b = render(c, R"({"output":{"format":"png","height":36,"width":64},"camera":{"roll_deg":-0.0,"vfov_deg":60}})");
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->status, 200);
  ASSERT_EQ(b->status, 200);
  EXPECT_EQ(a->body, b->body);
  const std::string etag = a->get_header_value("ETag");
  EXPECT_EQ(etag, b->get_header_value("ETag"));
  EXPECT_EQ(etag.front(), '"');
  auto nm = c.Post("/v1/render", {{"If-None-Match", "\"other\", " + etag}}, kSmallPng, "application/json");
  ASSERT_TRUE(nm);
  EXPECT_EQ(nm->status, 304);
  EXPECT_TRUE(nm->body.empty());
  EXPECT_EQ(nm->get_header_value("ETag"), etag);
  // A different scene, and the same scene as EXR, have other tags.
  auto other = c.Post("/v1/render", {{"If-None-Match", etag}}, R"({"sun":{"elevation_deg":5},"output":{"width":64,"height":36,"format":"png"}})",
                      "application/json");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 200);
  EXPECT_NE(other->get_header_value("ETag"), etag);
}

TEST(Server, AcceptHeaderChoosesTheFormatWhenTheRequestSaysBoth) {
  Running s;
  auto c = s.client();
  const std::string both = R"({"output":{"width":32,"height":18}})";
  auto exr = render(c, both, "image/x-exr");
  ASSERT_TRUE(exr);
  EXPECT_EQ(exr->status, 200);
  EXPECT_EQ(exr->get_header_value("Content-Type"), "image/x-exr");
  auto png = render(c, both);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_NE(png->get_header_value("ETag"), exr->get_header_value("ETag"));
  auto refused = render(c, R"({"output":{"width":32,"height":18,"format":"png"}})", "image/x-exr");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 406);
  EXPECT_EQ(jsonBody(refused)["status"], 406);

  EXPECT_EQ(negotiateFormat("both", "text/html, image/x-exr;q=0.5, image/png"), OutputFormat::Exr);
  EXPECT_EQ(negotiateFormat("both", "*/*"), OutputFormat::Png);
  EXPECT_EQ(negotiateFormat("both", "image/png;q=0, image/*"), OutputFormat::Exr);
  EXPECT_EQ(negotiateFormat("exr", "image/*"), OutputFormat::Exr);
  EXPECT_EQ(negotiateFormat("both", "text/html"), std::nullopt);
}

TEST(Server, BadInputGetsJsonErrors) {
  Running s;
  auto c = s.client();
  // Malformed JSON: 400 with the byte position.
  auto malformed = render(c, R"({"camera": {"pitch_deg": 1,}})");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  json m = jsonBody(malformed);
  EXPECT_EQ(m["position"], 27) << m.dump();  // the offset of the '}' after the comma
  EXPECT_NE(m["error"].get<std::string>().find("malformed JSON"), std::string::npos);
  auto empty = render(c, "");
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, 400);

  // Schema violations: 422 listing every bad field with its rule.
  auto invalid = render(c, R"({"camera":{"vfov_deg":500,"zoom":2},"sun":{"elevation_deg":"high"},"output":{"png_bits":12},"extra":{}})");
  ASSERT_TRUE(invalid);
  EXPECT_EQ(invalid->status, 422);
  std::map<std::string, std::string> rules;
  const json invalidBody = jsonBody(invalid);
  for (const auto& e : invalidBody["errors"]) rules[e["field"]] = e["rule"];
  EXPECT_EQ(rules.size(), 5u);
  EXPECT_EQ(rules["camera.vfov_deg"], "must be a number in [1, 170]");
  EXPECT_EQ(rules["camera.zoom"], "is not a known field");
  EXPECT_EQ(rules["sun.elevation_deg"], "must be a number in [-90, 90]");
  EXPECT_EQ(rules["output.png_bits"], "must be one of 8, 16");
  EXPECT_EQ(rules["extra"], "is not a known field");
  auto notObject = render(c, "[1, 2]");
  ASSERT_TRUE(notObject);
  EXPECT_EQ(notObject->status, 422);

  // width x height over the server's limit (1280 x 720 here): 422 before any work.
  auto metricsBefore = c.Get("/metrics");
  ASSERT_TRUE(metricsBefore);
  auto huge = render(c, R"({"output":{"width":4000,"height":4000}})");
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->status, 422);
  EXPECT_NE(jsonBody(huge)["errors"][0]["rule"].get<std::string>().find("at most 921600 pixels"), std::string::npos);
  auto metricsAfter = c.Get("/metrics");
  ASSERT_TRUE(metricsAfter);
  EXPECT_EQ(metric(metricsBefore->body, "cumulus_render_seconds_count"),
            metric(metricsAfter->body, "cumulus_render_seconds_count"));
  EXPECT_EQ(metric(metricsAfter->body, "cumulus_rejections_total{reason=\"pixels\"}"), 1.0);

  // A body over the limit (64 KiB here): 413, JSON.
  const std::string big = R"({"clouds":{"weather_map_png_base64":")" + std::string(100 * 1024, 'A') + "\"}}";
  auto tooBig = render(c, big);
  ASSERT_TRUE(tooBig);
  EXPECT_EQ(tooBig->status, 413);
  EXPECT_EQ(jsonBody(tooBig)["status"], 413);

  // Not JSON: 415.
  auto form = c.Post("/v1/render", "a=b", "application/x-www-form-urlencoded");
  ASSERT_TRUE(form);
  EXPECT_EQ(form->status, 415);
  EXPECT_EQ(jsonBody(form)["status"], 415);

  // Unknown route: 404; wrong method: 405 with Allow; both JSON.
  auto missing = c.Get("/v2/render");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(jsonBody(missing)["status"], 404);
  auto wrongMethod = c.Get("/v1/render");
  ASSERT_TRUE(wrongMethod);
  EXPECT_EQ(wrongMethod->status, 405);
  EXPECT_EQ(wrongMethod->get_header_value("Allow"), "POST, OPTIONS");
  EXPECT_EQ(jsonBody(wrongMethod)["status"], 405);
  auto deleteMetrics = c.Delete("/metrics");
  ASSERT_TRUE(deleteMetrics);
  EXPECT_EQ(deleteMetrics->status, 405);
  EXPECT_EQ(jsonBody(deleteMetrics)["status"], 405);

  // A bad deadline header: 400 naming it.
  auto badDeadline = c.Post("/v1/render", {{"X-Cumulus-Deadline-Ms", "soon"}}, kSmallPng, "application/json");
  ASSERT_TRUE(badDeadline);
  EXPECT_EQ(badDeadline->status, 400);
  EXPECT_NE(jsonBody(badDeadline)["error"].get<std::string>().find("X-Cumulus-Deadline-Ms"), std::string::npos);

  // The service is still fine.
  auto ok = render(c, kSmallPng);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
}

TEST(Server, ConcurrentClientsGetTheirOwnImages) {
  Running s;
  const int kClients = 4, kEach = 3;
  auto scene = [](int client, int i) {
    return R"({"sun":{"elevation_deg":)" + std::to_string(5 + 10 * client + i) +
           R"(},"output":{"width":48,"height":27,"format":"png"}})";
  };
  std::map<std::string, std::string> serial;
  {
    auto c = s.client();
    for (int k = 0; k < kClients; ++k)
      for (int i = 0; i < kEach; ++i) {
        auto r = render(c, scene(k, i));
        ASSERT_TRUE(r);
        ASSERT_EQ(r->status, 200);
        serial[scene(k, i)] = r->body;
      }
  }
  std::atomic<int> mismatches{0}, failures{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < kClients; ++k)
    threads.emplace_back([&, k] {
      auto c = s.client();
      for (int i = 0; i < kEach; ++i) {
        auto r = render(c, scene(k, i));
        if (!r || r->status != 200) ++failures;
        else if (r->body != serial.at(scene(k, i))) ++mismatches;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(mismatches, 0);
}

TEST(Server, ASecondServerOnAPortInUseFailsToBindWithTheReason) {
  Running first;
  ServerConfig config = testConfig();
  config.port = first.port();
  auto second = Service::create(config, testRenderer(), {});
  auto bound = second->bind();
  ASSERT_FALSE(bound.ok()) << "two servers share port " << first.port();
  EXPECT_NE(bound.error().message.find(std::to_string(first.port())), std::string::npos) << bound.error().message;
  second->shutdown();
}

TEST(Server, BurstBeyondTheQueueGets429WithRetryAfterAndNoServerError) {
  ServerConfig config = testConfig();
  config.queueDepth = 1;
  config.httpThreads = 16;
  // Slow renders make the queue fill deterministically (a 64x36 render alone takes milliseconds).
  Service::Hooks hooks;
  hooks.beforeRender = [](const RenderRequest&) -> Status {
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    return {};
  };
  Running s(config, hooks);
  {
    // Warm up first: the first cloud render compiles the cloud pipelines and allocates their
    // images, which is not what the burst should be charged with.
    auto c = s.client();
    auto warm = render(c, kSmallPng);
    ASSERT_TRUE(warm);
    ASSERT_EQ(warm->status, 200);
  }
  const size_t rssBefore_kib = residentKiB();
  std::atomic<int> ok{0}, tooMany{0}, serverErrors{0}, other{0}, missingRetryAfter{0};
  std::atomic<double> maxQueued{0};
  std::mutex otherMutex;
  std::string otherWhat;
  for (int round = 0; round < 3; ++round) {
    std::vector<std::thread> threads;
    for (int k = 0; k < 12; ++k)
      threads.emplace_back([&] {
        auto c = s.client();
        auto r = render(c, kSmallPng);
        if (!r) {
          ++other;
          std::lock_guard lock(otherMutex);
          otherWhat += httplib::to_string(r.error()) + "; ";
        } else if (r->status == 200) ++ok;
        else if (r->status == 429) {
          ++tooMany;
          if (std::atoi(r->get_header_value("Retry-After").c_str()) < 1) ++missingRetryAfter;
        } else if (r->status >= 500) ++serverErrors;
        else {
          ++other;
          std::lock_guard lock(otherMutex);
          otherWhat += std::to_string(r->status) + " " + r->body + "; ";
        }
      });
    threads.emplace_back([&] {
      auto c = s.client();
      for (int i = 0; i < 10; ++i) {
        auto m = c.Get("/metrics");
        if (m) maxQueued = std::max(maxQueued.load(), metric(m->body, "cumulus_queue_depth"));
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    for (auto& t : threads) t.join();
  }
  EXPECT_GT(ok, 0);
  EXPECT_GT(tooMany, 0);
  EXPECT_EQ(serverErrors, 0);
  EXPECT_EQ(other, 0) << otherWhat;
  EXPECT_EQ(missingRetryAfter, 0);
  EXPECT_LE(maxQueued, 1.0);
  // Bounded memory: refused requests hold nothing; 36 small requests must not grow the process
  // by more than a few images' worth (the Vulkan driver's pools aside).
  EXPECT_LT(residentKiB(), rssBefore_kib + 64 * 1024) << "resident set grew from " << rssBefore_kib << " KiB";
  auto m = s.client().Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(metric(m->body, "cumulus_rejections_total{reason=\"queue_full\"}"), double(tooMany));
  auto c = s.client();
  auto after = render(c, kSmallPng);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
}

TEST(Server, DeviceFailureFailsThatRequestAndTheWorkerRecreatesTheDevice) {
  std::atomic<bool> failNext{true};
  Service::Hooks hooks;
  hooks.beforeRender = [&](const RenderRequest&) -> Status {
    if (failNext.exchange(false)) return makeError(ErrorKind::DeviceLost, "injected device loss");
    return {};
  };
  Running s(testConfig(), hooks);
  auto c = s.client();
  auto failed = render(c, kSmallPng);
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->status, 500);
  json body = jsonBody(failed);
  EXPECT_EQ(body["kind"], "device lost");
  EXPECT_NE(body["error"].get<std::string>().find("injected device loss"), std::string::npos);
  s.waitReady();
  auto ok = render(c, kSmallPng);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(metric(m->body, "cumulus_device_recreations_total"), 1.0);
  EXPECT_EQ(metric(m->body, "cumulus_render_failures_total{kind=\"device lost\"}"), 1.0);
}

TEST(Server, DeadlinePassedGives503WithRetryAfter) {
  Service::Hooks hooks;
  hooks.beforeRender = [](const RenderRequest&) -> Status {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    return {};
  };
  Running s(testConfig(), hooks);
  auto c = s.client();
  auto late = c.Post("/v1/render", {{"X-Cumulus-Deadline-Ms", "100"}}, kSmallPng, "application/json");
  ASSERT_TRUE(late);
  EXPECT_EQ(late->status, 503);
  EXPECT_GE(std::atoi(late->get_header_value("Retry-After").c_str()), 1);
  EXPECT_NE(jsonBody(late)["error"].get<std::string>().find("deadline"), std::string::npos);
}

TEST(Server, MetricsArePrometheusText) {
  Running s;
  auto c = s.client();
  ASSERT_TRUE(render(c, kSmallPng));
  ASSERT_TRUE(c.Get("/nowhere"));
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->status, 200);
  EXPECT_EQ(m->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& t = m->body;
  EXPECT_EQ(metric(t, R"(cumulus_http_requests_total{route="/v1/render",method="POST",status="200"})"), 1.0);
  EXPECT_EQ(metric(t, R"(cumulus_http_requests_total{route="unmatched",method="GET",status="404"})"), 1.0);
  EXPECT_EQ(metric(t, "cumulus_render_seconds_count"), 1.0);
  EXPECT_EQ(metric(t, R"(cumulus_render_seconds_bucket{le="+Inf"})"), 1.0);
  EXPECT_EQ(metric(t, "cumulus_queue_depth"), 0.0);
  EXPECT_EQ(metric(t, "cumulus_ready"), 1.0);
  // Loaded from the test cache at start, then found in memory by the render.
  EXPECT_EQ(metric(t, R"(cumulus_lut_cache_hits_total{table="cloud_particle"})"), 1.0);
  EXPECT_EQ(metric(t, R"(cumulus_lut_cache_hits_total{table="atmosphere"})"), 2.0);
  EXPECT_EQ(metric(t, R"(cumulus_lut_cache_misses_total{table="atmosphere"})"), -1.0);
  // Every sample line is `name{labels} value` with a declared TYPE.
  std::istringstream in(t);
  std::string line;
  std::set<std::string> typed;
  while (std::getline(in, line)) {
    if (line.rfind("# TYPE ", 0) == 0) typed.insert(line.substr(7, line.find(' ', 7) - 7));
    if (line.empty() || line[0] == '#') continue;
    const std::string name = line.substr(0, line.find_first_of("{ "));
    std::string family = name;
    for (const char* suffix : {"_bucket", "_sum", "_count"})
      if (family.size() > strlen(suffix) && family.compare(family.size() - strlen(suffix), strlen(suffix), suffix) == 0 &&
          typed.count(family.substr(0, family.size() - strlen(suffix))))
        family = family.substr(0, family.size() - strlen(suffix));
    EXPECT_TRUE(typed.count(family)) << line;
    EXPECT_NO_THROW((void)std::stod(line.substr(line.rfind(' ') + 1))) << line;
  }
}

// ---- OpenAPI: the served document, its structure, and its sync with the validator.

namespace {

// Resolves "#/a/b" inside `doc`.
const ojson* resolve(const ojson& doc, const std::string& ref) {
  if (ref.rfind("#/", 0) != 0) return nullptr;
  const ojson* node = &doc;
  std::stringstream path(ref.substr(2));
  std::string key;
  while (std::getline(path, key, '/')) {
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
  }
  return node;
}

void collectRefs(const ojson& node, std::vector<std::string>& refs) {
  if (node.is_object()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (it.key() == "$ref" && it.value().is_string()) refs.push_back(it.value());
      collectRefs(it.value(), refs);
    }
  } else if (node.is_array()) {
    for (const auto& e : node) collectRefs(e, refs);
  }
}

// A value the schema property `p` must reject, or null when the property has no such value.
ojson outOfRange(const ojson& p) {
  const std::string type = p["type"];
  if (p.contains("enum")) return type == "integer" ? ojson(123457) : ojson("not-one-of-the-choices");
  if (type == "number" || type == "integer") return p["maximum"].get<double>() + 1.0;
  if (type == "boolean") return "yes";
  if (type == "string") return 42;  // a number where a string must be
  if (type == "array") {
    ojson a = ojson::array();
    for (int i = 0; i < p["minItems"].get<int>(); ++i) a.push_back(p["items"]["maximum"].get<double>() * 2.0 + 1.0);
    return a;
  }
  return nullptr;
}

}  // namespace

TEST(Server, OpenApiDocumentIsServedAndWellFormed) {
  Running s;
  auto r = s.client().Get("/openapi.json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const ojson doc = ojson::parse(r->body);
  EXPECT_EQ(doc, openApiDocument());
  EXPECT_EQ(doc["openapi"], "3.1.0");
  EXPECT_TRUE(doc["info"].contains("title"));
  EXPECT_EQ(doc["info"]["version"], kVersion);
  // Every endpoint the server answers is described, with responses for each operation.
  for (const char* path : {"/v1/render", "/healthz", "/readyz", "/metrics", "/openapi.json"}) {
    ASSERT_TRUE(doc["paths"].contains(path)) << path;
    for (const auto& [method, op] : doc["paths"][path].items()) {
      EXPECT_TRUE(op.contains("responses") && !op["responses"].empty()) << path << " " << method;
      EXPECT_TRUE(op.contains("operationId")) << path << " " << method;
    }
  }
  std::vector<std::string> refs;
  collectRefs(doc, refs);
  EXPECT_FALSE(refs.empty());
  for (const auto& ref : refs) EXPECT_NE(resolve(doc, ref), nullptr) << ref;
  // The request schema is the validator's own.
  ojson expected = requestJsonSchema();
  expected.erase("$schema");
  EXPECT_EQ(doc["components"]["schemas"]["RenderRequest"], expected);
}

TEST(Server, OpenApiRequestSchemaMatchesTheValidator) {
  Running s;
  auto c = s.client();
  const ojson doc = openApiDocument();
  const ojson& sections = doc["components"]["schemas"]["RenderRequest"]["properties"];
  // The schema and the validator's field list name the same fields.
  std::set<std::string> schemaFields, validatorFields;
  for (const auto& [section, spec] : sections.items())
    for (const auto& [name, p] : spec["properties"].items()) schemaFields.insert(section + "." + name);
  for (const auto& section : requestSchema())
    for (const auto& f : section.fields) validatorFields.insert(section.name + "." + f.name);
  EXPECT_EQ(schemaFields, validatorFields);

  // Every field's default, and its minimum and maximum, are accepted...
  ojson bad = ojson::object();
  size_t expectedBad = 0;
  for (const auto& [section, spec] : sections.items())
    for (const auto& [name, p] : spec["properties"].items()) {
      const std::string field = section + "." + name;
      std::vector<ojson> good = {p["default"]};
      if (p["type"] == "number" || (p["type"] == "integer" && !p.contains("enum"))) {
        good.push_back(p["minimum"]);
        good.push_back(p["maximum"]);
      }
      if (p.contains("enum"))
        for (const auto& e : p["enum"]) good.push_back(e);
      for (const auto& v : good) {
        ParseOutcome parsed = parseRequest(json::parse(ojson({{section, {{name, v}}}}).dump()));
        // A camera position at the range's ends is refused by the altitude rule, which the schema
        // cannot express; only schema rules must accept.
        const bool crossRule = field == "camera.position_m";
        if (!crossRule) {
          EXPECT_TRUE(parsed.ok()) << field << " = " << v.dump() << ": " << parsed.describe();
        }
      }
      // ...and a value out of range or of the wrong type is rejected with the field named.
      ojson v = outOfRange(p);
      ASSERT_FALSE(v.is_null()) << field << " has a type the walk does not know";
      bad[section][name] = v;
      ++expectedBad;
    }
  auto r = render(c, bad.dump());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 422) << r->body;
  std::set<std::string> named;
  const json body = jsonBody(r);
  for (const auto& e : body["errors"]) named.insert(e["field"]);
  EXPECT_EQ(named.size(), expectedBad);
  EXPECT_EQ(named, schemaFields);
}

// ---- The real binary: SIGTERM finishes what is in flight and exits 0.

TEST(ServerProcess, SigtermDrainsInFlightRequestsAndExitsZero) {
  int errPipe[2];
  ASSERT_EQ(pipe(errPipe), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(errPipe[1], 2);
    close(errPipe[0]);
    close(errPipe[1]);
    execl(CUMULUS_SERVER_PATH, CUMULUS_SERVER_PATH, "--port", "0", "--quiet", "--cache-dir", kLutCache.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(errPipe[1]);
  // The first line names the port; the rest of stderr is drained so the server never blocks.
  FILE* err = fdopen(errPipe[0], "r");
  ASSERT_NE(err, nullptr);
  char line[512];
  int port = 0;
  std::string stderrText;
  while (!port && std::fgets(line, sizeof line, err)) {
    stderrText += line;
    if (const char* p = std::strstr(line, "http://127.0.0.1:")) port = std::atoi(p + std::strlen("http://127.0.0.1:"));
  }
  ASSERT_GT(port, 0) << stderrText;
  std::thread drain([&] {
    while (std::fgets(line, sizeof line, err)) stderrText += line;
  });
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60, 0);
  bool ready = false;
  for (int i = 0; i < 600 && !ready; ++i) {
    auto r = c.Get("/readyz");
    ready = r && r->status == 200;
    if (!ready) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(ready) << stderrText;

  // A render long enough (~0.5 s) to be caught in flight.
  std::optional<httplib::Result> inFlight;
  std::thread client([&] {
    httplib::Client c2("127.0.0.1", port);
    c2.set_read_timeout(60, 0);
    inFlight.emplace(c2.Post("/v1/render", {{"Accept", "image/x-exr"}}, R"({"output":{"width":1280,"height":720}})",
                             "application/json"));
  });
  bool rendering = false;
  for (int i = 0; i < 2000 && !rendering; ++i) {
    auto m = c.Get("/metrics");
    rendering = m && metric(m->body, "cumulus_renders_in_flight") == 1.0;
    if (!rendering) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_TRUE(rendering) << "the render was never seen in flight";
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  client.join();
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  drain.join();
  fclose(err);
  ASSERT_TRUE(inFlight && *inFlight) << "the in-flight request was cut off: " << stderrText;
  const httplib::Response& res = **inFlight;
  EXPECT_EQ(res.status, 200);
  EXPECT_EQ(res.get_header_value("Content-Type"), "image/x-exr");
  EXPECT_TRUE(image::decodeExr(bytesOf(res.body)).ok());
  ASSERT_TRUE(WIFEXITED(status)) << stderrText;
  EXPECT_EQ(WEXITSTATUS(status), 0) << stderrText;
  // Nothing listens any more.
  httplib::Client after("127.0.0.1", port);
  EXPECT_FALSE(after.Get("/healthz"));
}
