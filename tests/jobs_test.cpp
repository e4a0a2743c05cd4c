// The jobs API of the HTTP service (/v1/jobs), tested as its clients see it: a real server on an
// ephemeral loopback port, a real HTTP client, the validated Vulkan device (any validation
// message fails the test), each test with its own results directory. Renders are tiny; where a
// test must see a job mid-way it holds the worker in the service's test hooks (beforeRender,
// afterJobStep) instead of relying on timing, so the tests are deterministic on a busy machine.
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "common/files.hpp"
#include "gpu_fixture.hpp"
#include "service_fixture.hpp"
#include "image/exr.hpp"
#include "image/png.hpp"
#include "service/server/openapi.hpp"
#include "service/server/server.hpp"
#include "service/server/tar.hpp"

namespace fs = std::filesystem;
using namespace cumulus;
using namespace cumulus::service;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// Every wait of a test on the service ends after this long: a failure, never a hang.
constexpr auto kPatience = 120s;

// A results directory of its own for the current test, empty.
fs::path freshResultsDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(CUMULUS_TEST_OUT_DIR) / "jobs" / info->name();
  fs::remove_all(dir);
  return dir;
}

ServerConfig testConfig(const fs::path& resultsDir) { return cumulus::test::serviceConfig(resultsDir); }
RendererOptions testRenderer() { return cumulus::test::serviceRenderer(); }
using Running = cumulus::test::RunningService;

json jsonOf(const httplib::Result& r) {
  if (!r) return {};
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << r->status << " " << r->body;
  return json::parse(r->body, nullptr, false);
}

httplib::Result postJob(httplib::Client& c, const std::string& body, const std::string& key = "") {
  httplib::Headers h;
  if (!key.empty()) h.emplace("Idempotency-Key", key);
  return c.Post("/v1/jobs", h, body, "application/json");
}

// Posts a job that must be accepted and returns its id.
std::string submit(httplib::Client& c, const std::string& body, const std::string& key = "") {
  auto r = postJob(c, body, key);
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 202) << r->body;
  return jsonOf(r).value("id", "");
}

json jobStatus(httplib::Client& c, const std::string& id) {
  auto r = c.Get("/v1/jobs/" + id);
  EXPECT_TRUE(r && r->status == 200) << (r ? r->body : "no answer");
  return r && r->status == 200 ? jsonOf(r) : json::object();
}

// Polls the job until `done(status)`; returns the last status.
template <class Pred>
json waitFor(httplib::Client& c, const std::string& id, Pred done, const std::string& what) {
  const auto until = std::chrono::steady_clock::now() + kPatience;
  json s;
  while (std::chrono::steady_clock::now() < until) {
    s = jobStatus(c, id);
    if (done(s)) return s;
    std::this_thread::sleep_for(10ms);
  }
  ADD_FAILURE() << "job " << id << " did not become " << what << "; last status " << s.dump();
  return s;
}

json waitState(httplib::Client& c, const std::string& id, const std::string& state) {
  return waitFor(c, id, [&](const json& s) { return s.value("state", "") == state; }, state);
}

json waitFinished(httplib::Client& c, const std::string& id) {
  return waitFor(
      c, id,
      [](const json& s) {
        const std::string st = s.value("state", "");
        return st == "succeeded" || st == "failed" || st == "cancelled";
      },
      "finished");
}

// Holds the worker at numbered points (job steps, renders) until the test lets it pass. Every
// wait gives up after kPatience, and release() lets everything pass (at the end of a test, so a
// failed assertion cannot leave the worker blocked).
class Gate {
 public:
  // Worker side: point n is reached; wait until the test allows it.
  void at(int n) {
    std::unique_lock lock(m_);
    reached_ = std::max(reached_, n);
    cv_.notify_all();
    cv_.wait_for(lock, kPatience, [&] { return allowed_ >= n || released_; });
  }
  // Test side.
  bool waitReached(int n) {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, kPatience, [&] { return reached_ >= n; });
  }
  void allow(int n) {
    std::lock_guard lock(m_);
    allowed_ = std::max(allowed_, n);
    cv_.notify_all();
  }
  void release() {
    std::lock_guard lock(m_);
    released_ = true;
    cv_.notify_all();
  }
  int reached() {
    std::lock_guard lock(m_);
    return reached_;
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  int reached_ = 0, allowed_ = 0;
  bool released_ = false;
};

// Releases a gate when the scope ends, before the Running declared earlier shuts down.
struct ReleaseAtEnd {
  Gate& gate;
  ~ReleaseAtEnd() { gate.release(); }
};

// Waits (up to kPatience) until `cond()`.
template <class Cond>
bool eventually(Cond cond) {
  const auto until = std::chrono::steady_clock::now() + kPatience;
  while (std::chrono::steady_clock::now() < until) {
    if (cond()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return cond();
}

std::vector<uint8_t> bytesOf(const std::string& s) { return {s.begin(), s.end()}; }

std::string readText(const fs::path& p) {
  auto t = readFileText(p);
  return t ? *t : "";
}

std::set<std::string> filesIn(const fs::path& dir) {
  std::set<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) names.insert(e.path().filename().string());
  return names;
}

const std::string kClearCube = R"({"kind":"cubemap","request":{"clouds":{"coverage":0},"output":{"width":32}}})";
const std::string kClearFrame = R"({"kind":"frame","request":{"clouds":{"coverage":0},"output":{"width":32,"height":18,"format":"png"}}})";
const std::string kSmallRender = R"({"clouds":{"coverage":0},"output":{"width":32,"height":18,"format":"png"}})";

}  // namespace

TEST(Jobs, CubeMapProgressGoesFromZeroToOneThroughEveryStep) {
  const fs::path dir = freshResultsDir();
  Gate start, steps;
  Service::Hooks hooks;
  hooks.beforeRender = [&](const RenderRequest&) -> Status {
    start.at(1);
    return {};
  };
  hooks.afterJobStep = [&](const std::string&, int done, int) { steps.at(done); };
  Running s(testConfig(dir), hooks);
  ReleaseAtEnd releaseStart{start}, releaseSteps{steps};
  auto c = s.client();

  auto posted = postJob(c, kClearCube);
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 202) << posted->body;
  const json created = jsonOf(posted);
  const std::string id = created["id"];
  EXPECT_EQ(posted->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(created["kind"], "cubemap");
  EXPECT_EQ(created["progress"], 0.0);
  EXPECT_EQ(created["steps_total"], 6);
  EXPECT_TRUE(created["estimated_seconds_left"].is_null());

  // Held before its render: running, nothing done, no estimate yet.
  ASSERT_TRUE(start.waitReached(1));
  json st = jobStatus(c, id);
  EXPECT_EQ(st["state"], "running");
  EXPECT_EQ(st["progress"], 0.0);
  EXPECT_TRUE(st["started_at"].is_string());
  EXPECT_TRUE(st["estimated_seconds_left"].is_null());
  start.allow(1);

  // Held after each cube face: the progress is published before the next step starts.
  for (int k = 1; k <= 6; ++k) {
    SCOPED_TRACE("step " + std::to_string(k));
    ASSERT_TRUE(steps.waitReached(k));
    st = jobStatus(c, id);
    EXPECT_EQ(st["state"], "running");
    EXPECT_EQ(st["steps_done"], k);
    EXPECT_DOUBLE_EQ(st["progress"].get<double>(), k / 6.0);
    ASSERT_TRUE(st["estimated_seconds_left"].is_number()) << st.dump();
    EXPECT_GE(st["estimated_seconds_left"].get<double>(), 0.0);
    if (k == 6) {
      EXPECT_EQ(st["estimated_seconds_left"].get<double>(), 0.0);
    }
    EXPECT_TRUE(st["finished_at"].is_null());
    // The list shows the same job.
    auto list = jsonOf(c.Get("/v1/jobs"));
    ASSERT_EQ(list["jobs"].size(), 1u);
    EXPECT_EQ(list["jobs"][0]["steps_done"], k);
    steps.allow(k);
  }

  st = waitState(c, id, "succeeded");
  EXPECT_EQ(st["progress"], 1.0);
  EXPECT_EQ(st["result_url"], "/v1/jobs/" + id + "/result");
  EXPECT_EQ(st["result_media_type"], "image/x-exr");
  const std::string created_at = st["created_at"], started = st["started_at"], finishedAt = st["finished_at"];
  EXPECT_LE(created_at, started);  // RFC 3339 UTC strings of one length order as times
  EXPECT_LE(started, finishedAt);

  auto result = c.Get("/v1/jobs/" + id + "/result");
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "image/x-exr");
  EXPECT_NE(result->get_header_value("Content-Disposition").find("cubemap-" + id + ".exr"), std::string::npos);
  EXPECT_EQ(st["result_bytes"], result->body.size());
  image::ExrEnvmap envmap = image::ExrEnvmap::None;
  auto exr = image::decodeExr(bytesOf(result->body), nullptr, &envmap);
  ASSERT_TRUE(exr.ok()) << exr.error().message;
  EXPECT_EQ(exr->width, 32);
  EXPECT_EQ(exr->height, 6 * 32);
  EXPECT_EQ(envmap, image::ExrEnvmap::Cube);
  // On disk: the record and the result, nothing else.
  EXPECT_EQ(filesIn(dir / id), (std::set<std::string>{"job.json", "result.exr"}));
  EXPECT_EQ(json::parse(readText(dir / id / "job.json"))["state"], "succeeded");
}

TEST(Jobs, CancellingStopsARunningJobAtItsNextStepAndAQueuedOneBeforeItStarts) {
  const fs::path dir = freshResultsDir();
  Gate steps;
  std::mutex m;
  std::map<std::string, int> stepCalls;
  Service::Hooks hooks;
  hooks.afterJobStep = [&](const std::string& id, int done, int) {
    {
      std::lock_guard lock(m);
      ++stepCalls[id];
    }
    steps.at(done);
  };
  Running s(testConfig(dir), hooks);
  ReleaseAtEnd release{steps};
  auto c = s.client();

  const std::string running = submit(c, kClearCube);
  const std::string queued = submit(c, kClearFrame);
  ASSERT_FALSE(running.empty());
  ASSERT_FALSE(queued.empty());
  steps.allow(1);
  ASSERT_TRUE(steps.waitReached(2));  // the first job is held after its second face
  EXPECT_EQ(jobStatus(c, queued)["state"], "queued");

  auto cancelQueued = c.Delete("/v1/jobs/" + queued);
  ASSERT_TRUE(cancelQueued);
  EXPECT_EQ(cancelQueued->status, 200);
  EXPECT_EQ(jsonOf(cancelQueued)["state"], "cancelled");

  auto cancel = c.Delete("/v1/jobs/" + running);
  ASSERT_TRUE(cancel);
  ASSERT_EQ(cancel->status, 200) << cancel->body;
  const json cancelled = jsonOf(cancel);
  EXPECT_EQ(cancelled["state"], "cancelled");
  EXPECT_TRUE(cancelled["finished_at"].is_string());
  EXPECT_EQ(cancelled["steps_done"], 2);
  steps.release();

  // The worker stops the job after the step it was in, and skips the queued one.
  ASSERT_TRUE(eventually([&] { return s.service().worker().gauges().inFlight == 0; }));
  {
    std::lock_guard lock(m);
    EXPECT_EQ(stepCalls[running], 2);
    EXPECT_EQ(stepCalls.count(queued), 0u);
  }
  for (const std::string& id : {running, queued}) {
    SCOPED_TRACE(id);
    EXPECT_EQ(jobStatus(c, id)["state"], "cancelled");
    auto r = c.Get("/v1/jobs/" + id + "/result");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 409);
    EXPECT_EQ(jsonOf(r)["job"]["state"], "cancelled");
    EXPECT_EQ(json::parse(readText(dir / id / "job.json"))["state"], "cancelled");
    EXPECT_EQ(filesIn(dir / id), std::set<std::string>{"job.json"});  // no partial result left
  }

  // The worker goes on serving frames and jobs.
  auto frame = c.Post("/v1/render", kSmallRender, "application/json");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 200);
  const std::string after = submit(c, kClearFrame);
  EXPECT_EQ(waitFinished(c, after)["state"], "succeeded");

  // Deleting a finished job removes it and its files.
  for (const std::string& id : {running, after}) {
    auto del = c.Delete("/v1/jobs/" + id);
    ASSERT_TRUE(del);
    EXPECT_EQ(del->status, 204);
    auto gone = c.Get("/v1/jobs/" + id);
    ASSERT_TRUE(gone);
    EXPECT_EQ(gone->status, 404);
    EXPECT_EQ(jsonOf(gone)["status"], 404);
    auto noResult = c.Get("/v1/jobs/" + id + "/result");
    ASSERT_TRUE(noResult);
    EXPECT_EQ(noResult->status, 404);
    EXPECT_FALSE(fs::exists(dir / id));
  }
  auto again = c.Delete("/v1/jobs/" + running);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 404);
}

TEST(Jobs, ARestartKeepsFinishedResultsAndRunsWhatWasQueuedOrRunning) {
  const fs::path dir = freshResultsDir();
  const std::string sequence =
      R"({"kind":"sequence","frames":3,"time_step_s":30,"request":{"clouds":{"coverage":0},"output":{"width":16,"height":8}}})";
  std::string finishedId, interruptedId, queuedId;
  std::string finishedBytes;
  {  // 1: a job that finishes.
    Running s(testConfig(dir));
    auto c = s.client();
    finishedId = submit(c, kClearFrame, "key-1");
    ASSERT_EQ(waitFinished(c, finishedId)["state"], "succeeded");
    auto r = c.Get("/v1/jobs/" + finishedId + "/result");
    ASSERT_TRUE(r && r->status == 200);
    finishedBytes = r->body;
  }
  {  // 2: a sequence stopped by the shutdown after two of its three frames, and a job behind it.
    std::atomic<RenderWorker*> worker{nullptr};
    std::atomic<bool> held{false};
    Service::Hooks hooks;
    hooks.afterJobStep = [&](const std::string&, int done, int) {
      if (done != 2) return;
      held = true;
      // Until the shutdown has begun: the job is then stopped at this step.
      eventually([&] { return worker.load() && worker.load()->stopping(); });
    };
    Running s(testConfig(dir), hooks);
    worker = &s.service().worker();
    auto c = s.client();
    EXPECT_EQ(jobStatus(c, finishedId)["state"], "succeeded");
    interruptedId = submit(c, sequence);
    queuedId = submit(c, kClearFrame);
    ASSERT_TRUE(eventually([&] { return held.load(); }));
  }
  EXPECT_EQ(json::parse(readText(dir / interruptedId / "job.json"))["state"], "queued");
  EXPECT_EQ(json::parse(readText(dir / queuedId / "job.json"))["state"], "queued");
  // The frames finished before the shutdown are kept for the next run.
  EXPECT_EQ(filesIn(dir / interruptedId), (std::set<std::string>{"frame_0000.exr", "frame_0001.exr", "job.json"}));
  {  // 3: the same directory again.
    std::mutex m;
    std::vector<std::pair<std::string, int>> steps;
    Service::Hooks hooks;
    hooks.afterJobStep = [&](const std::string& id, int done, int) {
      std::lock_guard lock(m);
      steps.emplace_back(id, done);
    };
    Running s(testConfig(dir), hooks);
    auto c = s.client();
    const json kept = jobStatus(c, finishedId);
    EXPECT_EQ(kept["state"], "succeeded");
    auto r = c.Get("/v1/jobs/" + finishedId + "/result");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(r->body, finishedBytes);
    const json a = waitFinished(c, interruptedId), b = waitFinished(c, queuedId);
    EXPECT_EQ(a["state"], "succeeded");
    EXPECT_EQ(b["state"], "succeeded");
    EXPECT_LE(a["finished_at"].get<std::string>(), b["started_at"].get<std::string>()) << "not in their original order";
    {
      std::lock_guard lock(m);
      // Only the sequence's third frame was rendered again, then the queued job's one step.
      EXPECT_EQ(steps, (std::vector<std::pair<std::string, int>>{{interruptedId, 3}, {queuedId, 1}}));
    }
    auto tar = c.Get("/v1/jobs/" + interruptedId + "/result");
    ASSERT_TRUE(tar);
    EXPECT_EQ(tar->status, 200);
    EXPECT_EQ(tar->get_header_value("Content-Type"), "application/x-tar");
    // The list keeps the creation order, and the Idempotency-Key survived the restart.
    const json list = jsonOf(c.Get("/v1/jobs"));
    ASSERT_EQ(list["jobs"].size(), 3u);
    EXPECT_EQ(list["jobs"][0]["id"], finishedId);
    EXPECT_EQ(list["jobs"][1]["id"], interruptedId);
    EXPECT_EQ(list["jobs"][2]["id"], queuedId);
    auto same = postJob(c, kClearFrame, "key-1");
    ASSERT_TRUE(same);
    EXPECT_EQ(same->status, 200);
    EXPECT_EQ(jsonOf(same)["id"], finishedId);
  }
}

TEST(Jobs, IdempotencyKeyGivesTheSameJobAndRefusesAnotherBody) {
  const fs::path dir = freshResultsDir();
  Running s(testConfig(dir));
  auto c = s.client();
  const std::string id = submit(c, kClearFrame, "order-17");
  ASSERT_FALSE(id.empty());
  // The same job spelled differently (key order, a default written out, the key quoted).
  auto same = postJob(
      c, R"({"request":{"output":{"format":"png","height":18,"width":32},"clouds":{"coverage":0},"sun":{"elevation_deg":30}},"kind":"frame"})",
      "\"order-17\"");
  ASSERT_TRUE(same);
  EXPECT_EQ(same->status, 200) << same->body;
  EXPECT_EQ(jsonOf(same)["id"], id);
  EXPECT_EQ(same->get_header_value("Location"), "/v1/jobs/" + id);

  auto other = postJob(c, R"({"kind":"frame","request":{"output":{"width":16,"height":9}}})", "order-17");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 422);
  const json conflict = jsonOf(other);
  ASSERT_EQ(conflict["errors"].size(), 1u);
  EXPECT_EQ(conflict["errors"][0]["field"], "Idempotency-Key");
  EXPECT_NE(conflict["error"].get<std::string>().find("Idempotency-Key"), std::string::npos);

  for (const std::string& bad : {std::string(256, 'k'), std::string("\"\""), std::string("a\tb")}) {
    auto r = postJob(c, kClearFrame, bad);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_NE(jsonOf(r)["error"].get<std::string>().find("Idempotency-Key"), std::string::npos);
  }

  // Concurrent retries with a new key: one job.
  std::vector<std::thread> threads;
  std::mutex m;
  std::multiset<int> statuses;
  std::set<std::string> ids;
  for (int i = 0; i < 4; ++i)
    threads.emplace_back([&] {
      auto cc = s.client();
      auto r = postJob(cc, kClearFrame, "order-18");
      std::lock_guard lock(m);
      statuses.insert(r ? r->status : -1);
      if (r) ids.insert(json::parse(r->body).value("id", ""));
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(statuses, (std::multiset<int>{200, 200, 200, 202}));
  EXPECT_EQ(ids.size(), 1u);
  EXPECT_EQ(jsonOf(c.Get("/v1/jobs"))["jobs"].size(), 2u);
  EXPECT_EQ(waitFinished(c, id)["state"], "succeeded");
  EXPECT_EQ(waitFinished(c, *ids.begin())["state"], "succeeded");
}

TEST(Jobs, QueueLimitGives429WithRetryAfter) {
  const fs::path dir = freshResultsDir();
  ServerConfig config = testConfig(dir);
  config.maxQueuedJobs = 1;
  Gate start;
  Service::Hooks hooks;
  hooks.beforeRender = [&](const RenderRequest&) -> Status {
    start.at(1);
    return {};
  };
  Running s(config, hooks);
  ReleaseAtEnd release{start};
  auto c = s.client();
  const std::string running = submit(c, kClearFrame);
  ASSERT_TRUE(start.waitReached(1));  // running, not queued
  const std::string queued = submit(c, kClearFrame);
  auto refused = postJob(c, kClearFrame);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 429);
  EXPECT_GE(std::atoi(refused->get_header_value("Retry-After").c_str()), 1);
  EXPECT_EQ(jsonOf(refused)["status"], 429);
  EXPECT_EQ(jsonOf(c.Get("/v1/jobs"))["jobs"].size(), 2u);
  start.release();
  EXPECT_EQ(waitFinished(c, running)["state"], "succeeded");
  EXPECT_EQ(waitFinished(c, queued)["state"], "succeeded");
  const std::string later = submit(c, kClearFrame);
  EXPECT_EQ(waitFinished(c, later)["state"], "succeeded");
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("cumulus_rejections_total{reason=\"jobs_queue_full\"} 1\n"), std::string::npos);
  EXPECT_NE(m->body.find("cumulus_jobs{state=\"succeeded\"} 3\n"), std::string::npos);
  EXPECT_NE(m->body.find("cumulus_jobs_queue_capacity 1\n"), std::string::npos);
}

namespace {

struct TarMember {
  std::string name;
  std::string header;  // the 512 header bytes
  std::string data;
};

// Reads a ustar archive; fails the test on anything malformed.
std::vector<TarMember> readTar(const std::string& tar) {
  std::vector<TarMember> members;
  EXPECT_EQ(tar.size() % 512, 0u);
  size_t at = 0;
  while (at + 512 <= tar.size()) {
    const std::string h = tar.substr(at, 512);
    if (h == std::string(512, '\0')) {
      EXPECT_EQ(tar.substr(at), std::string(1024, '\0')) << "the archive must end with two zero blocks";
      return members;
    }
    unsigned sum = 0;
    for (size_t i = 0; i < 512; ++i) sum += (i >= 148 && i < 156) ? unsigned(' ') : unsigned(uint8_t(h[i]));
    EXPECT_EQ(std::strtoul(h.substr(148, 7).c_str(), nullptr, 8), sum) << "checksum";
    EXPECT_EQ(h.substr(257, 6), std::string("ustar\0", 6));
    EXPECT_EQ(h[156], '0');
    const size_t size = std::strtoull(h.substr(124, 12).c_str(), nullptr, 8);
    TarMember m{h.substr(0, h.find('\0')), h, tar.substr(at + 512, size)};
    members.push_back(m);
    at += 512 + (size + 511) / 512 * 512;
  }
  ADD_FAILURE() << "no end-of-archive blocks";
  return members;
}

}  // namespace

TEST(Jobs, ASequenceIsADeterministicTarOfEveryFrameAsExr) {
  const fs::path dir = freshResultsDir();
  Running s(testConfig(dir));
  auto c = s.client();
  // "both" -> EXR for jobs; frame i at time_s 10 + 120 i.
  const std::string body =
      R"({"kind":"sequence","frames":3,"time_step_s":120,"request":{"clouds":{"quality":"draft","time_s":10},"output":{"width":24,"height":12,"exr_pixel":"half"}}})";
  const std::string first = submit(c, body), second = submit(c, body);
  const json st = waitFinished(c, first);
  ASSERT_EQ(st["state"], "succeeded") << st.dump();
  EXPECT_EQ(st["steps_total"], 3);
  EXPECT_EQ(st["format"], "exr");
  EXPECT_EQ(st["result_media_type"], "application/x-tar");
  ASSERT_EQ(waitFinished(c, second)["state"], "succeeded");
  auto r = c.Get("/v1/jobs/" + first + "/result");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/x-tar");
  EXPECT_EQ(filesIn(dir / first), (std::set<std::string>{"job.json", "result.tar"}));  // frames folded in

  const auto members = readTar(r->body);
  ASSERT_EQ(members.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    const TarMember& m = members[size_t(i)];
    EXPECT_EQ(m.name, "frame_000" + std::to_string(i) + ".exr");
    EXPECT_EQ(m.header.substr(100, 8), std::string("0000644\0", 8));                 // mode
    EXPECT_EQ(m.header.substr(108, 16), std::string("0000000\0" "0000000\0", 16));   // uid, gid
    EXPECT_EQ(m.header.substr(136, 12), std::string("00000000000\0", 12));            // mtime 0
    image::Attributes attributes;
    auto exr = image::decodeExr(bytesOf(m.data), &attributes);
    ASSERT_TRUE(exr.ok()) << exr.error().message;
    EXPECT_EQ(exr->width, 24);
    EXPECT_EQ(exr->height, 12);
    const json request = json::parse(attributes["cumulus:request"]);
    EXPECT_EQ(request["clouds"]["time_s"], 10.0 + 120.0 * i);
  }
  // The same job again: the same bytes.
  auto again = c.Get("/v1/jobs/" + second + "/result");
  ASSERT_TRUE(again);
  EXPECT_TRUE(again->body == r->body) << "two runs of one sequence gave different archives";
}

TEST(Jobs, AFrameIsServedBetweenTheStepsOfALongJob) {
  const fs::path dir = freshResultsDir();
  std::atomic<RenderWorker*> worker{nullptr};
  std::atomic<bool> frameAnswered{false}, waitedForFrame{false};
  Service::Hooks hooks;
  hooks.afterJobStep = [&](const std::string&, int done, int) {
    // After the first face: until the frame is waiting. After the second: until it is answered,
    // which only serving frames between the job's steps makes possible.
    if (done == 1) eventually([&] { return worker.load() && worker.load()->gauges().queued >= 1; });
    if (done == 2) waitedForFrame = eventually([&] { return frameAnswered.load(); });
  };
  Running s(testConfig(dir), hooks);
  worker = &s.service().worker();
  auto c = s.client();
  const std::string id = submit(c, kClearCube);
  ASSERT_FALSE(id.empty());
  waitState(c, id, "running");
  auto fc = s.client();
  auto frame = fc.Post("/v1/render", kSmallRender, "application/json");
  const json atAnswer = jobStatus(c, id);
  frameAnswered = true;
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 200);
  EXPECT_NE(atAnswer.value("state", ""), "succeeded") << "the frame waited for the whole job";
  const json done = waitFinished(c, id);
  EXPECT_EQ(done["state"], "succeeded");
  EXPECT_TRUE(waitedForFrame) << "the job's second step passed without the frame being answered";
}

TEST(Jobs, BadBodiesGet422NamingTheField) {
  const fs::path dir = freshResultsDir();
  Running s(testConfig(dir));
  auto c = s.client();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({})", "kind"},
      {R"({"kind":"video"})", "kind"},
      {R"({"kind":"frame","colour":1})", "colour"},
      {R"({"kind":"frame","frames":3})", "frames"},
      {R"({"kind":"cubemap","time_step_s":1})", "time_step_s"},
      {R"({"kind":"sequence","time_step_s":1})", "frames"},
      {R"({"kind":"sequence","frames":0,"time_step_s":1})", "frames"},
      {R"({"kind":"sequence","frames":2.5,"time_step_s":1})", "frames"},
      {R"({"kind":"sequence","frames":2})", "time_step_s"},
      {R"({"kind":"sequence","frames":3,"time_step_s":"soon"})", "time_step_s"},
      {R"({"kind":"sequence","frames":3,"time_step_s":-10})", "time_step_s"},  // frame 1 would be at t < 0
      {R"({"kind":"frame","request":[1]})", "request"},
      {R"({"kind":"frame","request":{"camera":{"vfov_deg":500}}})", "request.camera.vfov_deg"},
      {R"({"kind":"frame","request":{"lens":{}}})", "request.lens"},
      {R"({"kind":"panorama","request":{"camera":{"kind":"perspective"}}})", "request.camera.kind"},
      {R"({"kind":"panorama","request":{"output":{"width":33}}})", "request.output.width"},
      {R"({"kind":"cubemap","request":{"output":{"width":16,"height":16}}})", "request.output.height"},
      {R"({"kind":"frame","request":{"output":{"width":16384,"height":16384}}})", "request.output.width"},
      {R"([1, 2])", "(body)"},
  };
  for (const auto& [body, field] : cases) {
    SCOPED_TRACE(body);
    auto r = postJob(c, body);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    const json j = jsonOf(r);
    ASSERT_TRUE(j.contains("errors")) << r->body;
    std::set<std::string> fields;
    for (const auto& e : j["errors"]) fields.insert(e["field"]);
    EXPECT_EQ(fields, std::set<std::string>{field}) << r->body;
  }
  auto malformed = postJob(c, R"({"kind": "frame",})");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  EXPECT_TRUE(jsonOf(malformed).contains("position"));
  auto form = c.Post("/v1/jobs", "kind=frame", "application/x-www-form-urlencoded");
  ASSERT_TRUE(form);
  EXPECT_EQ(form->status, 415);
  // Nothing was created.
  EXPECT_TRUE(jsonOf(c.Get("/v1/jobs"))["jobs"].empty());
  EXPECT_TRUE(filesIn(dir).empty() || filesIn(dir) == std::set<std::string>{".lock"});

  // Unknown jobs: 404; other methods: 405 with Allow; all JSON, with bounded metric labels.
  for (const char* path : {"/v1/jobs/0123456789abcdef", "/v1/jobs/no-such-job/result"}) {
    auto r = c.Get(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 404);
    EXPECT_EQ(jsonOf(r)["status"], 404);
  }
  auto put = c.Put("/v1/jobs", "{}", "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 405);
  EXPECT_EQ(put->get_header_value("Allow"), "GET, POST, HEAD, OPTIONS");
  auto post = c.Post("/v1/jobs/0123456789abcdef", "{}", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);
  EXPECT_EQ(post->get_header_value("Allow"), "GET, DELETE, HEAD, OPTIONS");
  auto del = c.Delete("/v1/jobs/0123456789abcdef/result");
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 405);
  // Requests are counted once answered (httplib logs after sending), so the count may lag a little.
  for (const std::string series : {R"(cumulus_http_requests_total{route="/v1/jobs/{id}",method="GET",status="404"} 1)",
                                   R"(cumulus_http_requests_total{route="/v1/jobs/{id}/result",method="GET",status="404"} 1)"})
    EXPECT_TRUE(eventually([&] {
      auto m = c.Get("/metrics");
      return m && m->body.find(series + "\n") != std::string::npos;
    })) << series;
}

TEST(Jobs, OpenApiDescribesTheJobRoutes) {
  const auto doc = openApiDocument();
  const std::map<std::string, std::set<std::string>> operations = {
      {"/v1/jobs", {"post", "get"}}, {"/v1/jobs/{id}", {"get", "delete"}}, {"/v1/jobs/{id}/result", {"get"}}};
  for (const auto& [path, methods] : operations) {
    ASSERT_TRUE(doc["paths"].contains(path)) << path;
    for (const auto& method : methods) {
      ASSERT_TRUE(doc["paths"][path].contains(method)) << path << " " << method;
      EXPECT_TRUE(doc["paths"][path][method].contains("operationId"));
      EXPECT_FALSE(doc["paths"][path][method]["responses"].empty());
    }
  }
  EXPECT_TRUE(doc["paths"]["/v1/jobs"]["post"]["responses"].contains("202"));
  EXPECT_TRUE(doc["paths"]["/v1/jobs"]["post"]["responses"].contains("429"));
  EXPECT_TRUE(doc["paths"]["/v1/jobs/{id}/result"]["get"]["responses"].contains("409"));
  // The body schema names exactly the fields the parser takes.
  std::set<std::string> fields;
  for (const auto& [name, p] : doc["components"]["schemas"]["JobRequest"]["properties"].items()) fields.insert(name);
  EXPECT_EQ(fields, (std::set<std::string>{"kind", "request", "frames", "time_step_s"}));
  EXPECT_EQ(doc["components"]["schemas"]["JobRequest"]["properties"]["request"]["$ref"],
            "#/components/schemas/RenderRequest");
}

TEST(Jobs, TarWriterMatchesGnuTar) {
  const fs::path dir = freshResultsDir();
  fs::create_directories(dir / "in");
  const std::vector<std::pair<std::string, std::string>> files = {
      {"b.bin", std::string(1000, 'b')}, {"a.txt", "hello\n"}, {"empty", ""}, {"c512", std::string(512, 'c')}};
  std::vector<TarEntry> entries;
  for (const auto& [name, content] : files) {
    std::ofstream(dir / "in" / name, std::ios::binary) << content;
    entries.push_back({name, dir / "in" / name});
  }
  ASSERT_TRUE(writeTarAtomic(dir / "out.tar", entries).ok());
  const std::string tar = readText(dir / "out.tar");
  const auto members = readTar(tar);
  ASSERT_EQ(members.size(), 4u);
  EXPECT_EQ(members[0].name, "a.txt");  // sorted
  EXPECT_EQ(members[1].name, "b.bin");
  EXPECT_EQ(members[2].name, "c512");
  EXPECT_EQ(members[3].name, "empty");
  EXPECT_EQ(tar.size(), size_t(512 * (1 + 1) + 512 * (1 + 2) + 512 * (1 + 1) + 512 + 1024));
  // GNU tar extracts the same bytes and finds nothing to complain about.
  fs::create_directories(dir / "x");
  const std::string cmd = "tar -xf '" + (dir / "out.tar").string() + "' -C '" + (dir / "x").string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const auto& [name, content] : files) EXPECT_EQ(readText(dir / "x" / name), content) << name;
  // Names the format cannot hold are refused.
  EXPECT_FALSE(tarHeader(std::string(101, 'n'), 1).ok());
  EXPECT_FALSE(tarHeader("", 1).ok());
}

TEST(Jobs, ADeviceFailureInAJobRecreatesTheDeviceAndRunsTheJobAgain) {
  const fs::path dir = freshResultsDir();
  std::atomic<int> jobFailuresLeft{1};
  Service::Hooks hooks;
  hooks.beforeRender = [&](const RenderRequest& r) -> Status {
    if (r.camera.kind == "cubemap" && jobFailuresLeft.fetch_sub(1) > 0)
      return makeError(ErrorKind::DeviceLost, "injected device loss in a job");
    return {};
  };
  Running s(testConfig(dir), hooks);
  auto c = s.client();
  const std::string once = submit(c, kClearCube);
  EXPECT_EQ(waitFinished(c, once)["state"], "succeeded");
  // A job whose renders always lose the device fails, after a few attempts, saying why.
  jobFailuresLeft = 1000;
  const std::string always = submit(c, kClearCube);
  const json failed = waitFinished(c, always);
  EXPECT_EQ(failed["state"], "failed");
  EXPECT_NE(failed.value("error", "").find("injected device loss"), std::string::npos) << failed.dump();
  auto r = c.Get("/v1/jobs/" + always + "/result");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_EQ(filesIn(dir / always), std::set<std::string>{"job.json"});
  EXPECT_EQ(json::parse(readText(dir / always / "job.json"))["state"], "failed");
  // The service recovers.
  jobFailuresLeft = 0;
  const std::string after = submit(c, kClearCube);
  EXPECT_EQ(waitFinished(c, after)["state"], "succeeded");
}

TEST(Jobs, ADeviceFailureInAFrameServedBetweenStepsRequeuesTheJob) {
  const fs::path dir = freshResultsDir();
  std::atomic<RenderWorker*> worker{nullptr};
  std::atomic<bool> failFrame{true};
  std::mutex m;
  std::vector<int> steps;
  Service::Hooks hooks;
  hooks.beforeRender = [&](const RenderRequest& r) -> Status {
    if (r.camera.kind == "perspective" && failFrame.exchange(false))
      return makeError(ErrorKind::DeviceLost, "injected device loss in a frame");
    return {};
  };
  hooks.afterJobStep = [&](const std::string&, int done, int) {
    {
      std::lock_guard lock(m);
      steps.push_back(done);
    }
    // At the job's first step, until the frame waits: it is then served (and fails) right here.
    if (steps.size() == 1) eventually([&] { return worker.load() && worker.load()->gauges().queued >= 1; });
  };
  Running s(testConfig(dir), hooks);
  worker = &s.service().worker();
  auto c = s.client();
  const std::string id = submit(c, kClearCube);
  waitState(c, id, "running");
  auto frame = c.Post("/v1/render", kSmallRender, "application/json");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 500);
  EXPECT_EQ(jsonOf(frame)["kind"], "device lost");
  // The job stopped at that step, went back to the queue and ran again on the new device.
  const json done = waitFinished(c, id);
  EXPECT_EQ(done["state"], "succeeded");
  {
    std::lock_guard lock(m);
    EXPECT_EQ(steps, (std::vector<int>{1, 1, 2, 3, 4, 5, 6}));
  }
  auto again = c.Post("/v1/render", kSmallRender, "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);
  auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("cumulus_device_recreations_total 1\n"), std::string::npos);
}

TEST(Jobs, TwoServersCannotShareAResultsDirectory) {
  const fs::path dir = freshResultsDir();
  Running first(testConfig(dir));
  auto c = first.client();
  submit(c, kClearFrame);  // creates the directory and takes its lock
  auto second = Service::create(testConfig(dir), testRenderer(), {});
  auto bound = second->bind();
  ASSERT_FALSE(bound.ok()) << "two servers use " << dir;
  EXPECT_NE(bound.error().message.find(dir.string()), std::string::npos) << bound.error().message;
  EXPECT_NE(bound.error().message.find("--results-dir"), std::string::npos) << bound.error().message;
  second->shutdown();
}
