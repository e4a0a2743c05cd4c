#pragma once
// The render worker: the one thread that creates and owns the Renderer (and so the Vulkan
// device). HTTP threads hand it jobs through a bounded queue and wait on a future; they never
// touch the device. At start the worker loads (or computes and caches) the atmosphere tables of
// the default atmosphere and the reference-particle tables, and only then reports ready, so no
// request ever waits for the ~40 s cloud tables. A device failure fails the job it happened in;
// the worker then drops the Renderer and creates a new one before taking the next job.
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

struct JobResult {
  std::optional<Error> error;  // set: the render failed (DeviceLost, Internal, ...)
  std::vector<uint8_t> bytes;  // the encoded image
  double render_ms = 0.0;      // worker time: render + encode
  double queue_ms = 0.0;       // time spent waiting in the queue
  bool expired = false;        // not rendered: the deadline passed (or the caller left) while queued
};

struct RenderJob {
  RenderRequest request;
  OutputFormat format = OutputFormat::Png;
  Clock::time_point enqueued;
  Clock::time_point deadline;
  std::promise<JobResult> promise;
  // Set by the HTTP thread when it stops waiting (deadline): the worker then skips the job.
  std::atomic<bool> abandoned{false};
};

struct WorkerOptions {
  RendererOptions renderer;
  size_t queueDepth = 8;
  atmosphere::AtmosphereSettings preloadAtmosphere;  // tables loaded before ready (default: Earth)
  bool preloadCloudTables = true;
  // Called on the worker thread before each render; an error fails the job as if the render had
  // returned it. Tests inject device failures and slow renders with it; production leaves it empty.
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
  // Queues the job unless the queue is full, the tables are not loaded yet, or stop() was called.
  Submit submit(const std::shared_ptr<RenderJob>& job);
  // Renders what is queued, then ends the thread. New submissions are refused from now on.
  void stop();

  bool ready() const;
  std::string notReadyReason() const;  // why not ready ("loading tables", the device error, ...)
  QueueGauges gauges() const;
  double meanRenderMs() const;  // recent mean worker time per job, for Retry-After estimates

 private:
  void run();
  Status initialise();  // creates the renderer and loads the tables
  void process(RenderJob& job);

  WorkerOptions options_;
  Metrics& metrics_;
  std::unique_ptr<Renderer> renderer_;  // touched only by the worker thread
  std::thread thread_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<RenderJob>> queue_;
  bool stopping_ = false;
  bool ready_ = false;
  bool inFlight_ = false;
  std::string notReadyReason_ = "starting";
  double meanRenderMs_ = 0.0;
};

}  // namespace cumulus::service
