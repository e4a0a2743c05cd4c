#include "service/server/jobs.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>

#include "common/files.hpp"
#include "common/hash.hpp"
#include "common/log.hpp"
#include "core/version.hpp"
#include "service/server/tar.hpp"

namespace cumulus::service {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

constexpr double kMaxTime_s = 1e7;   // clouds.time_s's range is [0, 1e7]
constexpr int kMaxDeviceFailures = 3;  // a job whose own renders lose the device this often fails

int64_t nowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// RFC 3339 in UTC with milliseconds; null for "never".
ojson timestamp(int64_t unixMs) {
  if (unixMs <= 0) return nullptr;
  const time_t s = time_t(unixMs / 1000);
  tm t{};
  gmtime_r(&s, &t);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", t.tm_year + 1900, t.tm_mon + 1, t.tm_mday,
                t.tm_hour, t.tm_min, t.tm_sec, int(unixMs % 1000));
  return buf;
}

std::optional<JobState> parseState(const std::string& s) {
  for (JobState state : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed, JobState::Cancelled})
    if (s == toString(state)) return state;
  return std::nullopt;
}

bool isIntegral(const json& v) {
  return v.is_number_integer() || (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>());
}

std::string newJobId() {
  static std::mutex m;
  static std::mt19937_64 rng{[] {
    std::random_device rd;
    return (uint64_t(rd()) << 32) ^ rd() ^ uint64_t(nowUnixMs());
  }()};
  std::lock_guard lock(m);
  return toHex64(rng());
}

bool isJobId(const std::string& s) {
  return s.size() == 16 && std::all_of(s.begin(), s.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

}  // namespace

const char* toString(JobState state) {
  switch (state) {
    case JobState::Queued: return "queued";
    case JobState::Running: return "running";
    case JobState::Succeeded: return "succeeded";
    case JobState::Failed: return "failed";
    case JobState::Cancelled: return "cancelled";
  }
  return "?";
}

bool finished(JobState state) { return state != JobState::Queued && state != JobState::Running; }

// ---- the spec

ojson JobSpec::canonical() const {
  ojson j = {{"kind", kind}, {"request", canonicalJson(request)}};
  if (kind == "sequence") {
    j["frames"] = frames;
    j["time_step_s"] = timeStep_s;
  }
  return j;
}

int JobSpec::stepsTotal() const { return frames * Renderer::renderSteps(request); }

std::string JobSpec::resultName() const {
  return kind == "sequence" ? "result.tar" : std::string("result.") + toString(format);
}

std::string JobSpec::frameName(int frame) const {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%04d.%s", frame, toString(format));
  return buf;
}

const char* JobSpec::resultMediaType() const { return kind == "sequence" ? "application/x-tar" : mediaType(format); }

JobSpecOutcome parseJobSpec(const json& body, int64_t maxPixels) {
  JobSpecOutcome out;
  auto& errors = out.errors;
  JobSpec& spec = out.spec;
  if (!body.is_object()) {
    errors.push_back({"(body)", "must be a JSON object: {\"kind\", \"request\", \"frames\", \"time_step_s\"}"});
    return out;
  }
  for (const auto& [name, value] : body.items())
    if (name != "kind" && name != "request" && name != "frames" && name != "time_step_s")
      errors.push_back({name, "is not a known field"});

  const std::string kindRule = R"(must be one of "frame", "panorama", "cubemap", "sequence")";
  if (!body.contains("kind")) {
    errors.push_back({"kind", "is required; " + kindRule});
  } else if (!body["kind"].is_string() || !parseWorkKind(body["kind"].get<std::string>()).ok()) {
    errors.push_back({"kind", kindRule});
  } else {
    spec.kind = body["kind"].get<std::string>();
  }

  const bool sequence = spec.kind == "sequence";
  for (const char* name : {"frames", "time_step_s"}) {
    if (body.contains(name) && !sequence && !spec.kind.empty())
      errors.push_back({name, "is only for kind \"sequence\""});
    else if (!body.contains(name) && sequence)
      errors.push_back({name, "is required for kind \"sequence\""});
  }
  if (sequence && body.contains("frames")) {
    const json& f = body["frames"];
    if (!isIntegral(f) || f.get<double>() < 1 || f.get<double>() > kMaxJobFrames)
      errors.push_back({"frames", "must be an integer in [1, " + std::to_string(kMaxJobFrames) + "]"});
    else
      spec.frames = int(f.get<double>());
  }
  if (sequence && body.contains("time_step_s")) {
    const json& t = body["time_step_s"];
    if (!t.is_number() || !std::isfinite(t.get<double>()) || std::abs(t.get<double>()) > kMaxTime_s)
      errors.push_back({"time_step_s", "must be a number in [-10000000, 10000000]"});
    else
      spec.timeStep_s = t.get<double>();
  }

  json request = body.contains("request") ? body["request"] : json::object();
  if (!request.is_object()) {
    errors.push_back({"request", "must be an object (the render request of POST /v1/render)"});
    return out;
  }
  // A panorama or cube map job sets camera.kind itself; a request that says otherwise is a mistake.
  const char* forced = spec.kind == "panorama" ? "equirect" : spec.kind == "cubemap" ? "cubemap" : nullptr;
  if (forced && (!request.contains("camera") || request["camera"].is_object())) {
    json& camera = request["camera"];
    if (camera.contains("kind") && camera["kind"] != forced)
      errors.push_back({"request.camera.kind", std::string("must be \"") + forced + "\" (or left out) for a " +
                                                   spec.kind + " job"});
    else
      camera["kind"] = forced;
  }
  ParseOutcome parsed = parseRequest(request);
  for (const auto& e : parsed.errors) errors.push_back({"request." + e.field, e.rule});
  spec.request = parsed.request;
  if (!parsed.ok()) return out;

  const int64_t pixels = int64_t(spec.request.output.width) * spec.request.output.height;
  if (pixels > maxPixels)
    errors.push_back({"request.output.width", "output.width x output.height must be at most " + std::to_string(maxPixels) +
                                                  " pixels for a job on this server; " +
                                                  std::to_string(spec.request.output.width) + " x " +
                                                  std::to_string(spec.request.output.height) + " = " +
                                                  std::to_string(pixels)});
  if (sequence && spec.frames >= 1) {
    const double last = spec.request.clouds.time_s + double(spec.frames - 1) * spec.timeStep_s;
    if (last < 0.0 || last > kMaxTime_s)
      errors.push_back({"time_step_s", "must keep every frame's clouds.time_s (request.clouds.time_s + i x time_step_s) "
                                       "in [0, 10000000]; the last frame's would be " + std::to_string(last)});
  }
  spec.format = spec.request.output.format == "png" ? OutputFormat::Png : OutputFormat::Exr;
  return out;
}

// ---- a job

// What job.json says of a job's course. Changed only through JobStore::commit, which writes the
// file first: a state a client has seen is on disk.
struct JobRecorded {
  JobState state = JobState::Queued;
  int64_t startedMs = 0, finishedMs = 0;  // unix time; 0: not yet
  std::string error;
  uint64_t resultBytes = 0;
};

struct Job {
  std::string id;
  uint64_t seq = 0;  // creation order: the queue's order, also after a restart
  JobSpec spec;
  ojson specJson;    // spec.canonical()
  std::string key;   // Idempotency-Key, or empty
  int64_t createdMs = 0;  // unix time

  // Guarded by JobStore::mutex_.
  JobRecorded rec;  // changed only through JobStore::commit
  int stepsDone = 0, stepsTotal = 0;
  int runStepsStart = 0;       // steps already done when this run's clock started
  Clock::time_point runStart;  // for the estimate of the time left
  int deviceFailures = 0;
  bool active = false;   // the worker is executing it
  bool removed = false;  // deleted: nothing may write its files any more

  std::mutex io;  // serialises the writes of job.json (JobStore::commit)
};

// The worker's handle of a job.
struct StoreJob final : WorkerJob {
  StoreJob(JobStore& owner, std::shared_ptr<Job> j) : store(owner), job(std::move(j)) {}
  Outcome run(JobContext& context) override { return store.execute(job, context); }
  JobStore& store;
  std::shared_ptr<Job> job;
};

namespace {

ojson record(const Job& job, const JobRecorded& rec) {
  return {{"format_version", 1},
          {"id", job.id},
          {"seq", job.seq},
          {"spec", job.specJson},
          {"idempotency_key", job.key},
          {"state", toString(rec.state)},
          {"created_unix_ms", job.createdMs},
          {"started_unix_ms", rec.startedMs},
          {"finished_unix_ms", rec.finishedMs},
          {"error", rec.error},
          {"result", rec.state == JobState::Succeeded ? job.spec.resultName() : ""},
          {"result_bytes", rec.resultBytes},
          {"renderer", kRendererName}};
}

// Which of a job's files go: temporary files of interrupted writes; also its result; also a
// sequence's frames.
enum class Clean { Temporary, KeepFrames, Everything };

void removeFiles(const fs::path& dir, Clean what) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const bool temp = name.rfind('.', 0) == 0 && name.find(".tmp.") != std::string::npos;
    const bool result = name.rfind("result.", 0) == 0;
    const bool frame = name.rfind("frame_", 0) == 0;
    if (temp || (what != Clean::Temporary && result) || (what == Clean::Everything && frame)) fs::remove(entry.path(), ec);
  }
}

}  // namespace

// ---- the store

JobStore::JobStore(JobStoreOptions options, RenderWorker& worker, Metrics& metrics)
    : options_(std::move(options)), worker_(worker), metrics_(metrics) {
  load();
}

JobStore::~JobStore() {
  if (lockFd_ >= 0) ::close(lockFd_);  // releases the flock
}

Status JobStore::health() const {
  std::lock_guard lock(mutex_);
  if (unavailable_) return *unavailable_;
  return {};
}

Status JobStore::open() {
  if (lockFd_ >= 0) return {};
  std::error_code ec;
  fs::create_directories(options_.dir, ec);
  if (ec) return makeError(ErrorKind::Io, "cannot create the results directory '" + options_.dir.string() + "': " + ec.message());
  const fs::path lockPath = options_.dir / ".lock";
  const int fd = ::open(lockPath.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return makeError(ErrorKind::Io, "cannot open '" + lockPath.string() + "': " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return makeError(ErrorKind::Io, "the results directory '" + options_.dir.string() +
                                        "' is in use by another cumulus-server (its .lock is held); give each server "
                                        "its own --results-dir");
  }
  lockFd_ = fd;
  return {};
}

void JobStore::load() {
  std::error_code ec;
  if (!fs::is_directory(options_.dir, ec)) return;  // created with the first job
  {
    std::lock_guard lock(mutex_);
    if (Status s = open(); !s) {
      unavailable_ = s.error();
      log::error(s.error().message);
      return;
    }
  }
  std::vector<std::shared_ptr<Job>> loaded;
  std::vector<std::shared_ptr<Job>> changed;  // whose job.json must say what they are now
  for (const auto& entry : fs::directory_iterator(options_.dir, ec)) {
    const std::string id = entry.path().filename().string();
    if (!entry.is_directory() || !isJobId(id)) continue;
    auto skip = [&](const std::string& why) { log::warn("results directory: skipping " + entry.path().string() + ": " + why); };
    auto text = readFileText(entry.path() / "job.json");
    if (!text) {
      skip(text.error().message);
      continue;
    }
    const json j = json::parse(*text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || j.value("id", "") != id || !j.contains("spec")) {
      skip("job.json is not a job record");
      continue;
    }
    JobSpecOutcome spec = parseJobSpec(j["spec"], std::numeric_limits<int64_t>::max());
    const auto state = parseState(j.value("state", ""));
    if (!spec.errors.empty() || !state) {
      skip(spec.errors.empty() ? "unknown state" : "its spec no longer validates: " + spec.errors[0].field + " " + spec.errors[0].rule);
      continue;
    }
    auto job = std::make_shared<Job>();
    job->id = id;
    job->seq = j.value("seq", uint64_t(0));
    job->spec = spec.spec;
    job->specJson = job->spec.canonical();
    job->key = j.value("idempotency_key", "");
    job->createdMs = j.value("created_unix_ms", int64_t(0));
    job->rec.startedMs = j.value("started_unix_ms", int64_t(0));
    job->rec.finishedMs = j.value("finished_unix_ms", int64_t(0));
    job->rec.error = j.value("error", "");
    job->rec.resultBytes = j.value("result_bytes", uint64_t(0));
    job->rec.state = *state;
    job->stepsTotal = job->spec.stepsTotal();
    if (job->rec.state == JobState::Succeeded) {
      job->stepsDone = job->stepsTotal;
      const fs::path result = entry.path() / job->spec.resultName();
      if (!fs::is_regular_file(result, ec)) {
        log::warn("results directory: the result of job " + id + " is missing; the job is queued again");
        job->rec.state = JobState::Queued;
        job->rec.finishedMs = job->rec.startedMs = 0;
        changed.push_back(job);
      }
    } else if (job->rec.state == JobState::Running) {
      job->rec.state = JobState::Queued;  // the server stopped while it ran
      job->rec.startedMs = 0;
      changed.push_back(job);
    }
    // Interrupted writes leave temporary files; a job without a result keeps no partial result,
    // and only an unfinished sequence keeps its frames.
    removeFiles(entry.path(), job->rec.state == JobState::Succeeded ? Clean::Temporary
                              : job->rec.state == JobState::Queued  ? Clean::KeepFrames
                                                                : Clean::Everything);
    loaded.push_back(job);
  }
  std::sort(loaded.begin(), loaded.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
  size_t queued = 0;
  {
    std::lock_guard lock(mutex_);
    for (const auto& job : loaded) {
      jobs_[job->id] = job;
      if (!job->key.empty()) keys_[job->key] = job->id;
      nextSeq_ = std::max(nextSeq_, job->seq + 1);
    }
  }
  for (const auto& job : changed) commit(*job, {});
  for (const auto& job : loaded)
    if (job->rec.state == JobState::Queued) {
      worker_.submitJob(std::make_shared<StoreJob>(*this, job));
      ++queued;
    }
  if (!loaded.empty())
    log::info("results directory " + options_.dir.string() + ": " + std::to_string(loaded.size()) + " job(s), " +
              std::to_string(queued) + " queued to run");
}

double JobStore::secondsLeftLocked(const Job& job) const {
  if (job.rec.state == JobState::Succeeded) return 0.0;
  const int doneThisRun = job.stepsDone - job.runStepsStart;
  if (job.rec.state != JobState::Running || doneThisRun <= 0) return -1.0;
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - job.runStart).count();
  return elapsed_s / doneThisRun * double(job.stepsTotal - job.stepsDone);
}

ojson JobStore::statusLocked(const Job& job) const {
  const std::string url = "/v1/jobs/" + job.id;
  const double left = secondsLeftLocked(job);
  ojson s = {{"id", job.id},
             {"kind", job.spec.kind},
             {"state", toString(job.rec.state)},
             {"progress", job.stepsTotal > 0 ? double(job.stepsDone) / double(job.stepsTotal) : 0.0},
             {"steps_done", job.stepsDone},
             {"steps_total", job.stepsTotal},
             {"frames", job.spec.frames},
             {"format", toString(job.spec.format)},
             {"estimated_seconds_left", left < 0.0 ? ojson(nullptr) : ojson(std::round(left * 1000.0) / 1000.0)},
             {"created_at", timestamp(job.createdMs)},
             {"started_at", timestamp(job.rec.startedMs)},
             {"finished_at", timestamp(job.rec.finishedMs)},
             {"url", url}};
  if (!job.key.empty()) s["idempotency_key"] = job.key;
  if (job.rec.state == JobState::Failed) s["error"] = job.rec.error;
  if (job.rec.state == JobState::Succeeded) {
    s["result_url"] = url + "/result";
    s["result_media_type"] = job.spec.resultMediaType();
    s["result_bytes"] = job.rec.resultBytes;
  }
  return s;
}

bool JobStore::commit(Job& job, const std::function<bool(JobRecorded&)>& change,
                      const std::function<void(Job&)>& alsoInMemory) {
  std::lock_guard io(job.io);  // commits of a job are serialised: nothing changes rec meanwhile
  std::string text;
  {
    std::lock_guard lock(mutex_);
    if (job.removed) return false;
    JobRecorded next = job.rec;
    if (change && !change(next)) return false;
    text = record(job, next).dump(2) + "\n";
  }
  if (Status s = writeFileAtomic(jobDir(job.id) / "job.json", text.data(), text.size()); !s)
    log::error("job " + job.id + ": cannot record its state: " + s.error().message);
  std::lock_guard lock(mutex_);
  if (change) change(job.rec);
  if (alsoInMemory) alsoInMemory(job);
  return true;
}

JobStore::SubmitOutcome JobStore::submit(const JobSpec& spec, const std::string& idempotencyKey) {
  SubmitOutcome out;
  ojson specJson = spec.canonical();
  std::shared_ptr<Job> job;
  {
    std::lock_guard lock(mutex_);
    if (unavailable_) {
      out.error = unavailable_->message;
      return out;
    }
    if (!idempotencyKey.empty()) {
      if (auto it = keys_.find(idempotencyKey); it != keys_.end()) {
        const Job& other = *jobs_.at(it->second);
        out.what = other.specJson == specJson ? Submitted::Existing : Submitted::KeyConflict;
        out.id = other.id;
        out.status = statusLocked(other);
        if (out.what == Submitted::KeyConflict)
          out.error = "was used for job " + other.id + " with another body; use a new key for another job";
        return out;
      }
    }
    const size_t queued = size_t(std::count_if(jobs_.begin(), jobs_.end(), [](const auto& kv) {
      return kv.second->rec.state == JobState::Queued;
    }));
    if (queued >= options_.maxQueued) {
      out.what = Submitted::QueueFull;
      double left = -1.0;
      for (const auto& [id, j] : jobs_)
        if (j->rec.state == JobState::Running) left = secondsLeftLocked(*j);
      out.retryAfter_s = left > 0.0 ? left : 5.0;
      return out;
    }
    if (Status s = open(); !s) {
      out.error = s.error().message;
      return out;
    }
    job = std::make_shared<Job>();
    do job->id = newJobId();
    while (jobs_.count(job->id) || fs::exists(jobDir(job->id)));
    job->seq = nextSeq_++;
    job->spec = spec;
    job->specJson = std::move(specJson);
    job->key = idempotencyKey;
    job->createdMs = nowUnixMs();
    job->stepsTotal = spec.stepsTotal();
    // Written before the job is visible, under the lock: a second request with the same key
    // either finds the job or waits for it, and a job the caller was told of is on disk.
    std::error_code ec;
    fs::create_directories(jobDir(job->id), ec);
    const std::string text = record(*job, job->rec).dump(2) + "\n";
    Status written = ec ? Status(makeError(ErrorKind::Io, ec.message())) : writeFileAtomic(jobDir(job->id) / "job.json", text.data(), text.size());
    if (!written) {
      fs::remove_all(jobDir(job->id), ec);
      out.error = "cannot write the job to the results directory: " + written.error().message;
      return out;
    }
    jobs_[job->id] = job;
    if (!job->key.empty()) keys_[job->key] = job->id;
    out.what = Submitted::Created;
    out.id = job->id;
    out.status = statusLocked(*job);
  }
  metrics_.countJobSubmitted();
  worker_.submitJob(std::make_shared<StoreJob>(*this, job));
  return out;
}

std::optional<ojson> JobStore::status(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  return statusLocked(*it->second);
}

ojson JobStore::list() const {
  std::lock_guard lock(mutex_);
  std::vector<const Job*> ordered;
  for (const auto& [id, job] : jobs_) ordered.push_back(job.get());
  std::sort(ordered.begin(), ordered.end(), [](const Job* a, const Job* b) { return a->seq < b->seq; });
  ojson list = ojson::array();
  for (const Job* job : ordered) list.push_back(statusLocked(*job));
  return {{"jobs", std::move(list)}};
}

std::optional<JobStore::ResultFile> JobStore::result(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  const Job& job = *it->second;
  ResultFile r;
  r.state = job.rec.state;
  r.status = statusLocked(job);
  const double left = secondsLeftLocked(job);
  r.retryAfter_s = left > 0.0 ? left : 1.0;
  if (job.rec.state == JobState::Succeeded) {
    r.path = jobDir(id) / job.spec.resultName();
    r.mediaType = job.spec.resultMediaType();
    const std::string name = job.spec.resultName();
    r.downloadName = job.spec.kind + "-" + id + name.substr(name.find('.'));
  }
  return r;
}

JobStore::Removed JobStore::remove(const std::string& id, ojson* status) {
  std::shared_ptr<Job> job;
  bool deleted = false;
  {
    std::lock_guard lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return Removed::NotFound;
    job = it->second;
    if (finished(job->rec.state)) {
      jobs_.erase(it);
      if (auto k = keys_.find(job->key); !job->key.empty() && k != keys_.end() && k->second == id) keys_.erase(k);
      job->removed = deleted = true;
    }
  }
  if (!deleted) {
    bool clean = false;
    const int64_t now = nowUnixMs();
    const bool cancelled = commit(
        *job,
        [&](JobRecorded& r) {
          if (finished(r.state)) return false;
          r.state = JobState::Cancelled;
          r.finishedMs = now;
          return true;
        },
        [&](Job& j) {
          clean = !j.active;  // a running job's files are cleaned by the worker once it stops
          if (status) *status = statusLocked(j);
        });
    if (!cancelled) return remove(id, status);  // it finished meanwhile: delete it as finished
    if (clean) removeFiles(jobDir(id), Clean::Everything);
    metrics_.countJobFinished(toString(JobState::Cancelled));
    log::info("job " + id + " cancelled");
    return Removed::Cancelled;
  }
  std::lock_guard io(job->io);
  std::error_code ec;
  fs::remove_all(jobDir(id), ec);
  if (ec) log::warn("job " + id + ": cannot remove its directory: " + ec.message());
  return Removed::Deleted;
}

JobGauges JobStore::gauges() const {
  std::lock_guard lock(mutex_);
  JobGauges g;
  for (JobState s : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed, JobState::Cancelled})
    g.byState[toString(s)] = 0;
  for (const auto& [id, job] : jobs_) ++g.byState[toString(job->rec.state)];
  g.maxQueued = options_.maxQueued;
  return g;
}

bool JobStore::finish(Job& job, JobState state, const std::string& error, uint64_t resultBytes) {
  const int64_t now = nowUnixMs();
  const bool done = commit(
      job,
      [&](JobRecorded& r) {
        if (r.state == JobState::Cancelled) return false;  // a DELETE came first
        r.state = state;
        r.error = error;
        r.finishedMs = now;
        r.resultBytes = resultBytes;
        return true;
      },
      [&](Job& j) {
        j.active = false;
        if (state == JobState::Succeeded) j.stepsDone = j.stepsTotal;
      });
  if (!done) return false;
  metrics_.countJobFinished(toString(state));
  log::info("job " + job.id + " " + toString(state) + (error.empty() ? "" : ": " + error));
  return true;
}

bool JobStore::requeue(Job& job) {
  return commit(
      job,
      [](JobRecorded& r) {
        if (r.state == JobState::Cancelled) return false;
        r.state = JobState::Queued;
        r.startedMs = 0;
        return true;
      },
      [](Job& j) {
        j.active = false;
        j.stepsDone = 0;
      });
}

WorkerJob::Outcome JobStore::execute(const std::shared_ptr<Job>& jobPtr, JobContext& context) {
  Job& job = *jobPtr;
  const JobSpec& spec = job.spec;
  const fs::path dir = jobDir(job.id);
  const int perFrame = Renderer::renderSteps(spec.request);
  const bool sequence = spec.kind == "sequence";
  const int64_t now = nowUnixMs();
  const bool started = commit(
      job,
      [&](JobRecorded& r) {
        if (r.state != JobState::Queued) return false;  // cancelled while it waited
        r.state = JobState::Running;
        r.startedMs = now;
        return true;
      },
      [](Job& j) {
        j.active = true;
        j.stepsDone = j.runStepsStart = 0;
        j.runStart = Clock::now();
      });
  if (!started) return {};
  auto cancelled = [&] {
    std::lock_guard lock(mutex_);
    return job.rec.state == JobState::Cancelled;
  };

  bool interrupted = false;  // the worker is stopping or its device failed
  std::optional<Error> failure;
  int framesDone = 0;
  for (int i = 0; i < spec.frames && !interrupted && !failure && !cancelled(); ++i) {
    const fs::path file = dir / (sequence ? spec.frameName(i) : spec.resultName());
    std::error_code ec;
    if (sequence && fs::exists(file, ec)) {  // finished before the server stopped
      std::lock_guard lock(mutex_);
      job.stepsDone += perFrame;
      job.runStepsStart = job.stepsDone;
      job.runStart = Clock::now();
      ++framesDone;
      continue;
    }
    RenderRequest request = spec.request;
    request.clouds.time_s += double(i) * spec.timeStep_s;
    int base = 0;
    {
      std::lock_guard lock(mutex_);
      base = job.stepsDone;
    }
    const StepHook hook = [&](int done, int) {
      {
        std::lock_guard lock(mutex_);
        job.stepsDone = base + done;
      }
      if (options_.afterStep) options_.afterStep(job.id, base + done, job.stepsTotal);
      if (!context.between()) {
        interrupted = true;
        return false;
      }
      return !cancelled();
    };
    Status before = context.beforeRender ? context.beforeRender(request) : Status{};
    Result<RenderOutput> out = before ? context.renderer.render(request, hook) : Result<RenderOutput>(before.error());
    if (!out) {
      if (out.error().kind != ErrorKind::Cancelled) failure = out.error();
      break;  // Cancelled: the hook stopped it (a cancel, or the worker's interruption)
    }
    // Frames waiting since the last step are served before the encoding (seconds for a large
    // EXR), and again before the write. A stop asked for here still lets this frame complete.
    if (!context.between()) interrupted = true;
    auto bytes = encodeOutput(request, out->image, spec.format);
    if (bytes && !context.between()) interrupted = true;
    Status written = bytes ? writeFileAtomic(file, *bytes) : Status(bytes.error());
    if (!written) {
      failure = written.error().withContext(sequence ? "frame " + std::to_string(i) : "the result");
      break;
    }
    ++framesDone;
  }

  // A cancelled job leaves no files (or, deleted meanwhile, no directory); its state and time
  // were recorded by the DELETE.
  auto windDownCancelled = [&]() -> WorkerJob::Outcome {
    bool removed = false;
    {
      std::lock_guard lock(mutex_);
      job.active = false;
      removed = job.removed;
    }
    std::lock_guard io(job.io);
    std::error_code ec;
    if (removed) fs::remove_all(dir, ec);
    else removeFiles(dir, Clean::Everything);
    return {};
  };
  auto failWith = [&](const Error& e) -> WorkerJob::Outcome {
    removeFiles(dir, Clean::Everything);
    if (!finish(job, JobState::Failed, std::string(toString(e.kind)) + ": " + e.message)) return windDownCancelled();
    return {e, false};
  };
  if (cancelled()) return windDownCancelled();
  if (failure) {
    const bool retry = [&] {
      std::lock_guard lock(mutex_);
      return failure->kind == ErrorKind::DeviceLost && ++job.deviceFailures < kMaxDeviceFailures;
    }();
    if (!retry) return failWith(*failure);
    removeFiles(dir, sequence ? Clean::KeepFrames : Clean::Everything);
    if (!requeue(job)) return windDownCancelled();
    log::warn("job " + job.id + ": the device failed (" + failure->message + "); the job runs again");
    return {*failure, true};
  }
  if (framesDone < spec.frames) {  // interrupted: back to the queue, first in line
    if (!requeue(job)) return windDownCancelled();
    return {{}, true};
  }
  if (sequence) {
    std::vector<TarEntry> entries;
    for (int i = 0; i < spec.frames; ++i) entries.push_back({spec.frameName(i), dir / spec.frameName(i)});
    if (Status s = writeTarAtomic(dir / spec.resultName(), entries); !s) return failWith(s.error());
    for (const auto& e : entries) {
      std::error_code ec;
      fs::remove(e.file, ec);
    }
  }
  std::error_code ec;
  const uint64_t bytes = fs::file_size(dir / spec.resultName(), ec);
  if (ec) return failWith(makeError(ErrorKind::Io, "the result file is gone: " + ec.message()));
  if (!finish(job, JobState::Succeeded, "", bytes)) return windDownCancelled();
  return {};
}

}  // namespace cumulus::service
