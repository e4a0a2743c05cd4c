#pragma once
// The jobs of /v1/jobs: long renders (a frame, a panorama, a cube map, a sequence of frames)
// that run in the background on the render worker, report progress, can be cancelled, and keep
// their results on disk.
//
// On disk (the results directory, --results-dir): one directory per job,
//   <results-dir>/<id>/job.json      the job: id, kind, the canonical request, frames, time step,
//                                    output format, Idempotency-Key, state, timestamps, error,
//                                    result file (rewritten atomically on every change of state)
//   <results-dir>/<id>/result.exr    the result: result.exr or result.png for one image,
//                                    result.tar (frame_0000.exr, ...) for a sequence
//   <results-dir>/<id>/frame_0000.exr  a sequence's finished frames while it runs
// and <results-dir>/.lock, held (flock) while a server uses the directory. Every file is written
// to a temporary name and renamed. At start the store loads every job: finished ones stay
// available; queued or running ones (the server stopped or died) are queued again in their
// original order, a sequence keeping the frames it had finished.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "core/output.hpp"
#include "core/request.hpp"
#include "core/work.hpp"
#include "service/server/metrics.hpp"
#include "service/server/worker.hpp"

namespace cumulus::service {

enum class JobState { Queued, Running, Succeeded, Failed, Cancelled };
const char* toString(JobState state);  // "queued", ...
bool finished(JobState state);         // succeeded, failed or cancelled

// What a job renders: the body of POST /v1/jobs, validated.
struct JobSpec {
  std::string kind;           // "frame", "panorama", "cubemap", "sequence"
  RenderRequest request;      // camera.kind "equirect" for a panorama, "cubemap" for a cube map
  int frames = 1;             // sequence: frame i renders at clouds.time_s + i * timeStep_s
  double timeStep_s = 0.0;
  OutputFormat format = OutputFormat::Exr;  // output.format; "both" -> EXR

  // {"kind", "request" (canonical), "frames", "time_step_s"}: what job.json stores and what an
  // Idempotency-Key is compared by.
  nlohmann::ordered_json canonical() const;
  int stepsTotal() const;                          // frames x Renderer::renderSteps(request)
  std::string resultName() const;                 // "result.exr", "result.png", "result.tar"
  std::string frameName(int frame) const;          // "frame_0007.exr"
  const char* resultMediaType() const;
};

inline constexpr int kMaxJobFrames = kMaxSequenceFrames;  // the CLI's limit too

struct JobSpecOutcome {
  JobSpec spec;
  std::vector<FieldError> errors;  // fields named as in the body: "kind", "request.camera.vfov_deg"
};
// Validates a POST /v1/jobs body; output.width x output.height over `maxPixels` is an error.
JobSpecOutcome parseJobSpec(const nlohmann::json& body, int64_t maxPixels);

struct JobStoreOptions {
  std::filesystem::path dir;  // the results directory
  size_t maxQueued = 16;      // jobs waiting to run; more -> QueueFull
  // Called on the worker thread after each step of a job, once its progress is published and
  // before the waiting frames are served. Tests slow jobs down or hold them with it.
  std::function<void(const std::string& id, int done, int total)> afterStep;
};

struct Job;          // jobs.cpp
struct JobRecorded;  // jobs.cpp

class JobStore {
 public:
  // Loads the directory (if it exists) and queues its unfinished jobs on `worker`.
  JobStore(JobStoreOptions options, RenderWorker& worker, Metrics& metrics);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Why the results directory cannot be used (held by another server, unreadable); ok if fine.
  Status health() const;
  const std::filesystem::path& dir() const { return options_.dir; }

  enum class Submitted { Created, Existing, KeyConflict, QueueFull, Unavailable };
  struct SubmitOutcome {
    Submitted what = Submitted::Unavailable;
    nlohmann::ordered_json status;  // Created, Existing: the job; KeyConflict: the other job
    std::string id;
    std::string error;              // Unavailable, KeyConflict
    double retryAfter_s = 1.0;      // QueueFull
  };
  // Creates a job, or with an Idempotency-Key already used by the same spec, returns that job.
  SubmitOutcome submit(const JobSpec& spec, const std::string& idempotencyKey);

  std::optional<nlohmann::ordered_json> status(const std::string& id) const;
  nlohmann::ordered_json list() const;  // {"jobs": [status, ...]} in creation order

  struct ResultFile {
    JobState state = JobState::Queued;
    nlohmann::ordered_json status;
    std::filesystem::path path;  // set when succeeded
    std::string mediaType, downloadName;
    double retryAfter_s = 1.0;   // not finished yet: the estimate of the time left
  };
  std::optional<ResultFile> result(const std::string& id) const;

  enum class Removed { Cancelled, Deleted, NotFound };
  // A queued or running job is cancelled (a running one stops at its next step); a finished one
  // is removed with its files. `status` gets the job's status after a cancel.
  Removed remove(const std::string& id, nlohmann::ordered_json* status);

  JobGauges gauges() const;

 private:
  friend struct StoreJob;
  Status open();  // creates the directory and takes its lock (mutex_ held)
  void load();
  nlohmann::ordered_json statusLocked(const Job& job) const;
  // Writes job.json as `change` makes the job's record, then changes it in memory (and runs
  // `alsoInMemory`, under the lock): a state a client can see is on disk first. `change` returns
  // false to leave everything as it is (commit then returns false too); empty: rewrite as it is.
  bool commit(Job& job, const std::function<bool(JobRecorded&)>& change,
              const std::function<void(Job&)>& alsoInMemory = {});
  WorkerJob::Outcome execute(const std::shared_ptr<Job>& job, JobContext& context);
  // The job's end (false: it was cancelled meanwhile, nothing changed).
  bool finish(Job& job, JobState state, const std::string& error, uint64_t resultBytes = 0);
  bool requeue(Job& job);  // back to queued after an interruption (false: cancelled meanwhile)
  std::filesystem::path jobDir(const std::string& id) const { return options_.dir / id; }
  double secondsLeftLocked(const Job& job) const;

  JobStoreOptions options_;
  RenderWorker& worker_;
  Metrics& metrics_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
  std::map<std::string, std::string> keys_;  // Idempotency-Key -> job id
  uint64_t nextSeq_ = 1;
  int lockFd_ = -1;
  std::optional<Error> unavailable_;
};

}  // namespace cumulus::service
