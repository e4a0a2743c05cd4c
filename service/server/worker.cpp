#include "service/server/worker.hpp"

#include "common/log.hpp"

namespace cumulus::service {
namespace {

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// How long the worker waits before trying again to create a device that failed to come up.
constexpr auto kInitRetryInterval = std::chrono::seconds(2);

}  // namespace

RenderWorker::RenderWorker(WorkerOptions options, Metrics& metrics) : options_(std::move(options)), metrics_(metrics) {}

RenderWorker::~RenderWorker() { stop(); }

void RenderWorker::start() { thread_ = std::thread([this] { run(); }); }

RenderWorker::Submit RenderWorker::submit(const std::shared_ptr<FrameTask>& frame) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return Submit::Stopping;
    if (!ready_) return Submit::NotReady;
    if (queue_.size() >= options_.queueDepth) return Submit::QueueFull;
    queue_.push_back(frame);
  }
  cv_.notify_one();
  return Submit::Queued;
}

void RenderWorker::submitJob(std::shared_ptr<WorkerJob> job) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
}

void RenderWorker::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool RenderWorker::ready() const {
  std::lock_guard lock(mutex_);
  return ready_;
}

bool RenderWorker::stopping() const {
  std::lock_guard lock(mutex_);
  return stopping_;
}

std::string RenderWorker::notReadyReason() const {
  std::lock_guard lock(mutex_);
  return ready_ ? "" : notReadyReason_;
}

QueueGauges RenderWorker::gauges() const {
  std::lock_guard lock(mutex_);
  return {queue_.size(), options_.queueDepth, inFlight_ ? 1u : 0u, ready_};
}

double RenderWorker::meanRenderMs() const {
  std::lock_guard lock(mutex_);
  return meanRenderMs_;
}

std::vector<std::string> RenderWorker::validationMessages() const {
  std::lock_guard lock(mutex_);
  return validationMessages_;
}

void RenderWorker::collectValidationMessages() {
  if (!renderer_) return;
  auto& log = renderer_->context().validationLog();
  if (log.total() == 0) return;
  auto messages = log.messages();
  if (messages.empty()) messages.push_back(std::to_string(log.total()) + " validation message(s), text not kept");
  log.clear();
  std::lock_guard lock(mutex_);
  validationMessages_.insert(validationMessages_.end(), messages.begin(), messages.end());
}

Status RenderWorker::initialise() {
  {
    std::lock_guard lock(mutex_);
    notReadyReason_ = "creating the Vulkan device and loading the precomputed tables";
  }
  const auto t0 = Clock::now();
  CUMULUS_ASSIGN(renderer_, Renderer::create(options_.renderer));
  CUMULUS_ASSIGN(const atmosphere::PrecomputeReport atm, renderer_->precompute(options_.preloadAtmosphere));
  metrics_.countLut("atmosphere", !atm.computed);
  if (!atm.cacheWarning.empty()) log::warn("atmosphere tables: " + atm.cacheWarning);
  if (options_.preloadCloudTables) {
    lut::CloudLutReport cloud;
    auto tables = renderer_->cloudLuts(&cloud);
    if (!tables) return tables.error();
    metrics_.countLut("cloud_particle", !cloud.computed);
    if (!cloud.cacheWarning.empty()) log::warn("reference-particle tables: " + cloud.cacheWarning);
    if (cloud.computed) log::info("computed the reference-particle tables in " + std::to_string(int(cloud.wall_ms)) + " ms");
  }
  log::info("render worker ready on " + renderer_->context().chosenDevice().name + " in " +
            std::to_string(int(msSince(t0))) + " ms");
  return {};
}

void RenderWorker::run() {
  for (;;) {
    if (!renderer_) {
      Status s = initialise();
      collectValidationMessages();
      std::unique_lock lock(mutex_);
      if (s) {
        ready_ = true;
      } else {
        renderer_.reset();
        notReadyReason_ = "the render device could not be set up: " + s.error().message;
        log::error(notReadyReason_ + " (retrying)");
        cv_.wait_for(lock, kInitRetryInterval, [this] { return stopping_; });
        if (stopping_) {
          // No device: what is queued cannot be rendered; fail it rather than hang its clients.
          // Queued jobs stay with their owner (the job store keeps them for the next start).
          for (auto& frame : queue_) frame->promise.set_value({s.error(), {}, 0.0, 0.0});
          queue_.clear();
          break;
        }
        continue;
      }
    }
    std::shared_ptr<FrameTask> frame;
    std::shared_ptr<WorkerJob> job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty() || !jobs_.empty(); });
      if (!queue_.empty()) {  // frames first: they are small and someone waits for each
        frame = std::move(queue_.front());
        queue_.pop_front();
      } else if (stopping_) {
        break;  // everything queued is rendered; jobs wait for the next start
      } else {
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      inFlight_ = true;
    }
    if (frame) process(*frame);
    else runJob(job);
    collectValidationMessages();
    if (deviceFailed_) dropDevice();
    std::lock_guard lock(mutex_);
    inFlight_ = false;
  }
  collectValidationMessages();
  renderer_.reset();  // the device is released by the thread that owns it
}

void RenderWorker::dropDevice() {
  // The context refuses all later work once lost; a new Renderer is the only way forward.
  deviceFailed_ = false;
  metrics_.countDeviceRecreation();
  renderer_.reset();
  std::lock_guard lock(mutex_);
  ready_ = false;
  notReadyReason_ = "recreating the render device after a failure";
}

void RenderWorker::runJob(const std::shared_ptr<WorkerJob>& job) {
  JobContext context{*renderer_, [this] { return serveWaitingFrames(); }, options_.beforeRender};
  WorkerJob::Outcome outcome = job->run(context);
  if (!outcome.status) {
    metrics_.countRenderFailure(toString(outcome.status.error().kind));
    if (outcome.status.error().kind == ErrorKind::DeviceLost) {
      log::error("a job failed with a device failure, recreating the device: " + outcome.status.error().message);
      deviceFailed_ = true;
    }
  }
  if (outcome.requeue) {
    std::lock_guard lock(mutex_);
    if (!stopping_) jobs_.push_front(job);  // it keeps its place: first in line
  }
}

bool RenderWorker::serveWaitingFrames() {
  // Only the frames waiting now: frames arriving meanwhile wait for the next step, so a steady
  // stream of frames cannot stall the job either.
  size_t waiting = 0;
  {
    std::lock_guard lock(mutex_);
    waiting = queue_.size();
  }
  for (size_t i = 0; i < waiting && !deviceFailed_; ++i) {
    std::shared_ptr<FrameTask> frame;
    {
      std::lock_guard lock(mutex_);
      if (queue_.empty()) break;
      frame = std::move(queue_.front());
      queue_.pop_front();
    }
    process(*frame);
  }
  collectValidationMessages();
  std::lock_guard lock(mutex_);
  return !stopping_ && !deviceFailed_;
}

void RenderWorker::process(FrameTask& frame) {
  FrameResult result;
  result.queue_ms = msSince(frame.enqueued);
  // Nobody waits for an abandoned or expired frame any more: rendering it would only delay the rest.
  if (frame.abandoned || Clock::now() >= frame.deadline) {
    result.expired = true;
    result.error = makeError(ErrorKind::Internal, "the request's deadline passed while it was queued");
    frame.promise.set_value(std::move(result));
    return;
  }
  if (deviceFailed_) {  // a frame served between job steps after the device failed: not rendered
    result.error = makeError(ErrorKind::DeviceLost, "the render device failed; it is being recreated");
    frame.promise.set_value(std::move(result));
    return;
  }
  const auto t0 = Clock::now();
  auto fail = [&](const Error& e) {
    metrics_.countRenderFailure(toString(e.kind));
    result.error = e;
    if (e.kind == ErrorKind::DeviceLost) {
      // The renderer is dropped once the worker is back at its loop: this frame may have been
      // served between the steps of a job whose render still holds the renderer.
      log::error("render failed with a device failure, recreating the device: " + e.message);
      deviceFailed_ = true;
      std::lock_guard lock(mutex_);
      ready_ = false;
      notReadyReason_ = "recreating the render device after a failure";
    }
  };
  Status hook = options_.beforeRender ? options_.beforeRender(frame.request) : Status{};
  if (!hook) {
    fail(hook.error());
  } else if (auto out = renderer_->render(frame.request); !out) {
    fail(out.error());
  } else {
    metrics_.countLut("atmosphere", !out->precompute.computed);
    if (auto bytes = encodeOutput(frame.request, out->image, frame.format); !bytes) {
      fail(bytes.error());
    } else {
      result.bytes = std::move(bytes).value();
      result.render_ms = msSince(t0);
      metrics_.observeRenderSeconds(result.render_ms / 1000.0);
      std::lock_guard lock(mutex_);
      // An exponential mean over roughly the last eight renders.
      meanRenderMs_ = meanRenderMs_ == 0.0 ? result.render_ms : 0.875 * meanRenderMs_ + 0.125 * result.render_ms;
    }
  }
  result.render_ms = msSince(t0);
  frame.promise.set_value(std::move(result));
}

}  // namespace cumulus::service
