#pragma once
// The render worker: the one thread that creates and owns the Renderer (and so the Vulkan
// device). HTTP threads hand it frames (POST /v1/render) through a bounded queue and wait on a
// future; they never touch the device. Long work (the jobs of /v1/jobs) waits in a second,
// FIFO queue and runs one job at a time when no frame waits; between the steps of a job (a
// frame, a cube face) the worker first serves every frame waiting at that moment, so a long job
// delays a frame by at most one step. At start the worker loads (or computes and caches) the
// atmosphere tables of the default atmosphere and the reference-particle tables, and only then
// reports ready, so no request ever waits for the ~40 s cloud tables. A device failure fails
// the frame or job it happened in; the worker then drops the Renderer and creates a new one
// before taking the next piece of work.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/result.hpp"
#include "core/output.hpp"
#include "core/renderer.hpp"
#include "service/server/metrics.hpp"

namespace cumulus::service {

using Clock = std::chrono::steady_clock;

struct FrameResult {
  std::optional<Error> error;  // set: the render failed (DeviceLost, Internal, ...)
  std::vector<uint8_t> bytes;  // the encoded image
  double render_ms = 0.0;      // worker time: render + encode
  double queue_ms = 0.0;       // time spent waiting in the queue
  bool expired = false;        // not rendered: the deadline passed (or the caller left) while queued
};

// One image of POST /v1/render.
struct FrameTask {
  RenderRequest request;
  OutputFormat format = OutputFormat::Png;
  Clock::time_point enqueued;
  Clock::time_point deadline;
  std::promise<FrameResult> promise;
  // Set by the HTTP thread when it stops waiting (deadline): the worker then skips the task.
  std::atomic<bool> abandoned{false};
};

// What a long job gets from the worker while it runs on the worker thread.
struct JobContext {
  Renderer& renderer;
  // Call after every step: serves the frames waiting now, then says whether the job may go on
  // (false: the worker is stopping or its device failed; the job stops and is queued again).
  std::function<bool()> between;
  // WorkerOptions::beforeRender, to call before each render of the job (may be empty).
  const std::function<Status(const RenderRequest&)>& beforeRender;
};

// Long work in the worker's FIFO job queue (a job of the jobs API).
class WorkerJob {
 public:
  virtual ~WorkerJob() = default;
  struct Outcome {
    Status status;         // an error of kind DeviceLost makes the worker recreate its device
    bool requeue = false;  // stopped by JobContext::between (or a device failure): run it again first
  };
  virtual Outcome run(JobContext& context) = 0;
};

struct WorkerOptions {
  RendererOptions renderer;
  size_t queueDepth = 8;
  atmosphere::AtmosphereSettings preloadAtmosphere;  // tables loaded before ready (default: Earth)
  bool preloadCloudTables = true;
  // Called on the worker thread before each render (of a frame, and of each frame of a job); an
  // error fails it as if the render had returned it. Tests inject device failures and slow
  // renders with it; production leaves it empty.
  std::function<Status(const RenderRequest&)> beforeRender;
};

class RenderWorker {
 public:
  enum class Submit { Queued, QueueFull, NotReady, Stopping };

  RenderWorker(WorkerOptions options, Metrics& metrics);
  ~RenderWorker();  // stop()
  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  void start();
  // Queues the frame unless the queue is full, the tables are not loaded yet, or stop() was called.
  Submit submit(const std::shared_ptr<FrameTask>& frame);
  // Queues a long job at the back of the job queue (no limit here: the job store keeps one).
  // Jobs are taken even before the worker is ready; after stop() they are kept but never run.
  void submitJob(std::shared_ptr<WorkerJob> job);
  // Renders the frames queued, stops the running job at its next step, then ends the thread.
  // New frames are refused from now on; queued jobs are left to their owner.
  void stop();

  bool ready() const;
  bool stopping() const;
  std::string notReadyReason() const;  // why not ready ("loading tables", the device error, ...)
  QueueGauges gauges() const;
  double meanRenderMs() const;  // recent mean worker time per frame, for Retry-After estimates
  // Every message the validation layer reported on the worker's devices so far (with
  // --validation; tests fail on any).
  std::vector<std::string> validationMessages() const;

 private:
  void run();
  Status initialise();  // creates the renderer and loads the tables
  void process(FrameTask& frame);
  void runJob(const std::shared_ptr<WorkerJob>& job);
  bool serveWaitingFrames();  // JobContext::between
  void collectValidationMessages();
  void dropDevice();          // after a device failure: the renderer goes, a new one comes next

  WorkerOptions options_;
  Metrics& metrics_;
  std::unique_ptr<Renderer> renderer_;  // touched only by the worker thread
  bool deviceFailed_ = false;           // worker thread only: drop the renderer when back at the top
  std::thread thread_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<FrameTask>> queue_;
  std::deque<std::shared_ptr<WorkerJob>> jobs_;
  bool stopping_ = false;
  bool ready_ = false;
  bool inFlight_ = false;
  std::string notReadyReason_ = "starting";
  double meanRenderMs_ = 0.0;
  std::vector<std::string> validationMessages_;
};

}  // namespace cumulus::service
