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

RenderWorker::Submit RenderWorker::submit(const std::shared_ptr<RenderJob>& job) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return Submit::Stopping;
    if (!ready_) return Submit::NotReady;
    if (queue_.size() >= options_.queueDepth) return Submit::QueueFull;
    queue_.push_back(job);
  }
  cv_.notify_one();
  return Submit::Queued;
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
          for (auto& job : queue_) job->promise.set_value({s.error(), {}, 0.0, 0.0});
          queue_.clear();
          break;
        }
        continue;
      }
    }
    std::shared_ptr<RenderJob> job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping, and everything queued is done
      job = std::move(queue_.front());
      queue_.pop_front();
      inFlight_ = true;
    }
    process(*job);
    std::lock_guard lock(mutex_);
    inFlight_ = false;
  }
  renderer_.reset();  // the device is released by the thread that owns it
}

void RenderWorker::process(RenderJob& job) {
  JobResult result;
  result.queue_ms = msSince(job.enqueued);
  // Nobody waits for an abandoned or expired job any more: rendering it would only delay the rest.
  if (job.abandoned || Clock::now() >= job.deadline) {
    result.expired = true;
    result.error = makeError(ErrorKind::Internal, "the request's deadline passed while it was queued");
    job.promise.set_value(std::move(result));
    return;
  }
  const auto t0 = Clock::now();
  auto fail = [&](const Error& e) {
    metrics_.countRenderFailure(toString(e.kind));
    result.error = e;
    if (e.kind == ErrorKind::DeviceLost) {
      // The context refuses all later work once lost; a new Renderer is the only way forward.
      log::error("render failed with a device failure, recreating the device: " + e.message);
      metrics_.countDeviceRecreation();
      renderer_.reset();
      std::lock_guard lock(mutex_);
      ready_ = false;
      notReadyReason_ = "recreating the render device after a failure";
    }
  };
  Status hook = options_.beforeRender ? options_.beforeRender(job.request) : Status{};
  if (!hook) {
    fail(hook.error());
  } else if (auto out = renderer_->render(job.request); !out) {
    fail(out.error());
  } else {
    metrics_.countLut("atmosphere", !out->precompute.computed);
    if (auto bytes = encodeOutput(job.request, out->image, job.format); !bytes) {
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
  job.promise.set_value(std::move(result));
}

}  // namespace cumulus::service
