#pragma once
// The HTTP render service: routes, validation, content negotiation, ETags, error bodies,
// metrics and the request log, on cpp-httplib. HTTP threads parse, validate and queue; the
// RenderWorker renders; the JobStore keeps the jobs of /v1/jobs. Every answer that is not an
// image (or a job's archive) is JSON (or Prometheus text).
#include <memory>
#include <string>

#include "common/result.hpp"
#include "service/server/config.hpp"
#include "service/server/jobs.hpp"
#include "service/server/metrics.hpp"
#include "service/server/worker.hpp"

namespace httplib {
class Server;
}

namespace cumulus::service {

class Service {
 public:
  struct Hooks {
    std::function<Status(const RenderRequest&)> beforeRender;  // see WorkerOptions::beforeRender
    std::function<void(const std::string& id, int done, int total)> afterJobStep;  // JobStoreOptions::afterStep
  };

  // Starts the render worker (it becomes ready once its tables are loaded), loads the results
  // directory (queueing its unfinished jobs again) and sets up the routes.
  static std::unique_ptr<Service> create(const ServerConfig& config, const RendererOptions& renderer, Hooks hooks = {});
  ~Service();

  // Binds config.address:config.port (port 0: any free port) and returns the port; fails also
  // when the results directory cannot be used (e.g. another server holds it).
  Result<int> bind();
  // Serves until shutdown(), then lets the requests in flight and the queued renders finish.
  void run();
  // Stops accepting connections; run() returns once what was accepted is answered. Any thread.
  void shutdown();

  const ServerConfig& config() const { return config_; }  // resultsDir resolved
  RenderWorker& worker() { return *worker_; }
  JobStore& jobs() { return *jobs_; }
  Metrics& metrics() { return metrics_; }

 private:
  Service() = default;
  void setUpRoutes();
  void setUpJobRoutes();

  ServerConfig config_;
  Metrics metrics_;
  std::unique_ptr<JobStore> jobs_;  // destroyed after the worker, whose jobs refer to it
  std::unique_ptr<RenderWorker> worker_;
  std::unique_ptr<httplib::Server> http_;
  int listenSocket_ = -1;                   // set by the socket-options hook when binding
  static constexpr int kListenBacklog = 512;
};

// Which image a request gets: output.format when it is "png" or "exr", otherwise the first of
// image/png, image/x-exr the Accept header admits (image/*, */* or no header: PNG). nullopt: the
// request's format is not acceptable (406).
std::optional<OutputFormat> negotiateFormat(const std::string& outputFormat, const std::string& accept);

// ETag of a request whose output.format is already the chosen one: a hash of the canonical
// request and the renderer version, quoted.
std::string requestEtag(const RenderRequest& request);

}  // namespace cumulus::service
