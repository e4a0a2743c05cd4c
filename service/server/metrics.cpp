#include "service/server/metrics.hpp"

#include <cstdio>
#include <tuple>

namespace cumulus::service {
namespace {

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);  // 0.005, not 0.0050000000000000001
  return buf;
}

void header(std::string& out, const char* name, const char* type, const char* help) {
  out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

void labelled(std::string& out, const char* name, const char* label, const std::map<std::string, uint64_t>& values) {
  for (const auto& [key, count] : values)
    out += std::string(name) + "{" + label + "=\"" + key + "\"} " + std::to_string(count) + "\n";
}

}  // namespace

void Metrics::countRequest(const std::string& route, const std::string& method, int status) {
  std::lock_guard lock(mutex_);
  ++requests_[{route, method, status}];
}

void Metrics::observeRenderSeconds(double seconds) {
  std::lock_guard lock(mutex_);
  ++renderCount_;
  renderSum_s_ += seconds;
  for (size_t i = 0; i < kRenderSecondsBuckets.size(); ++i)
    if (seconds <= kRenderSecondsBuckets[i]) {
      ++bucketCounts_[i];
      break;
    }
}

void Metrics::countRejection(const std::string& reason) {
  std::lock_guard lock(mutex_);
  ++rejections_[reason];
}

void Metrics::countLut(const std::string& table, bool hit) {
  std::lock_guard lock(mutex_);
  ++(hit ? lutHits_ : lutMisses_)[table];
}

void Metrics::countRenderFailure(const std::string& kind) {
  std::lock_guard lock(mutex_);
  ++renderFailures_[kind];
}

void Metrics::countDeviceRecreation() {
  std::lock_guard lock(mutex_);
  ++deviceRecreations_;
}

void Metrics::countJobSubmitted() {
  std::lock_guard lock(mutex_);
  ++jobsSubmitted_;
}

void Metrics::countJobFinished(const std::string& state) {
  std::lock_guard lock(mutex_);
  ++jobsFinished_[state];
}

std::string Metrics::render(const QueueGauges& g, const JobGauges& jobs) const {
  std::lock_guard lock(mutex_);
  std::string out;
  header(out, "cumulus_http_requests_total", "counter", "HTTP requests answered, by route pattern, method and status.");
  for (const auto& [key, count] : requests_) {
    const auto& [route, method, status] = key;
    out += "cumulus_http_requests_total{route=\"" + route + "\",method=\"" + method + "\",status=\"" +
           std::to_string(status) + "\"} " + std::to_string(count) + "\n";
  }
  header(out, "cumulus_render_seconds", "histogram", "Worker time per render: rendering and encoding the image.");
  uint64_t cumulative = 0;
  for (size_t i = 0; i < kRenderSecondsBuckets.size(); ++i) {
    cumulative += bucketCounts_[i];
    out += "cumulus_render_seconds_bucket{le=\"" + number(kRenderSecondsBuckets[i]) + "\"} " + std::to_string(cumulative) + "\n";
  }
  out += "cumulus_render_seconds_bucket{le=\"+Inf\"} " + std::to_string(renderCount_) + "\n";
  out += "cumulus_render_seconds_sum " + number(renderSum_s_) + "\n";
  out += "cumulus_render_seconds_count " + std::to_string(renderCount_) + "\n";
  header(out, "cumulus_queue_depth", "gauge", "Renders waiting for the worker.");
  out += "cumulus_queue_depth " + std::to_string(g.queued) + "\n";
  header(out, "cumulus_queue_capacity", "gauge", "Configured queue depth; a request beyond it gets 429.");
  out += "cumulus_queue_capacity " + std::to_string(g.capacity) + "\n";
  header(out, "cumulus_renders_in_flight", "gauge", "Renders the worker is running (0 or 1).");
  out += "cumulus_renders_in_flight " + std::to_string(g.inFlight) + "\n";
  header(out, "cumulus_ready", "gauge", "1 when the device is up and the tables are loaded.");
  out += std::string("cumulus_ready ") + (g.ready ? "1" : "0") + "\n";
  header(out, "cumulus_rejections_total", "counter", "Requests refused before or instead of rendering, by reason.");
  labelled(out, "cumulus_rejections_total", "reason", rejections_);
  header(out, "cumulus_lut_cache_hits_total", "counter", "Precomputed tables found in memory or in the disk cache.");
  labelled(out, "cumulus_lut_cache_hits_total", "table", lutHits_);
  header(out, "cumulus_lut_cache_misses_total", "counter", "Precomputed tables that had to be computed.");
  labelled(out, "cumulus_lut_cache_misses_total", "table", lutMisses_);
  header(out, "cumulus_render_failures_total", "counter", "Renders that failed, by error kind.");
  labelled(out, "cumulus_render_failures_total", "kind", renderFailures_);
  header(out, "cumulus_device_recreations_total", "counter", "Times the worker recreated its Vulkan device after a failure.");
  out += "cumulus_device_recreations_total " + std::to_string(deviceRecreations_) + "\n";
  header(out, "cumulus_jobs", "gauge", "Jobs of /v1/jobs the server holds, by state.");
  for (const auto& [state, count] : jobs.byState)
    out += "cumulus_jobs{state=\"" + state + "\"} " + std::to_string(count) + "\n";
  header(out, "cumulus_jobs_queue_capacity", "gauge", "Configured limit of queued jobs; a job beyond it gets 429.");
  out += "cumulus_jobs_queue_capacity " + std::to_string(jobs.maxQueued) + "\n";
  header(out, "cumulus_jobs_submitted_total", "counter", "Jobs created by POST /v1/jobs.");
  out += "cumulus_jobs_submitted_total " + std::to_string(jobsSubmitted_) + "\n";
  header(out, "cumulus_jobs_finished_total", "counter", "Jobs that ended, by final state.");
  labelled(out, "cumulus_jobs_finished_total", "state", jobsFinished_);
  return out;
}

}  // namespace cumulus::service
