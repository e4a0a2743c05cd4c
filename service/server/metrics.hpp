#pragma once
// Service metrics, rendered by hand in the Prometheus text exposition format (version 0.0.4).
// Label values come from fixed sets (route patterns, status codes, reasons), never from the
// caller, so the number of series stays bounded whatever the traffic.
#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

namespace cumulus::service {

// Upper bounds of the render-time histogram in seconds: 64x36 clear sky on lavapipe takes a few
// milliseconds, a cloudy 4K frame tens of seconds.
inline constexpr std::array<double, 12> kRenderSecondsBuckets = {0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
                                                                 0.5,   1.0,  2.5,   5.0,  10.0, 30.0};

struct QueueGauges {
  size_t queued = 0;    // renders waiting
  size_t capacity = 0;  // the configured queue depth
  size_t inFlight = 0;  // 0 or 1: the worker's current render
  bool ready = false;
};

struct JobGauges {
  std::map<std::string, size_t> byState;  // every state of a job, by name, with its count
  size_t maxQueued = 0;
};

class Metrics {
 public:
  void countRequest(const std::string& route, const std::string& method, int status);
  void observeRenderSeconds(double seconds);
  void countRejection(const std::string& reason);  // queue_full, not_ready, deadline, pixels, body_size
  void countLut(const std::string& table, bool hit);
  void countRenderFailure(const std::string& kind);
  void countDeviceRecreation();
  void countJobSubmitted();
  void countJobFinished(const std::string& state);  // succeeded, failed, cancelled

  std::string render(const QueueGauges& gauges, const JobGauges& jobs = {}) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::array<uint64_t, kRenderSecondsBuckets.size()> bucketCounts_{};  // non-cumulative
  uint64_t renderCount_ = 0;
  double renderSum_s_ = 0.0;
  std::map<std::string, uint64_t> rejections_;
  std::map<std::string, uint64_t> lutHits_, lutMisses_;
  std::map<std::string, uint64_t> renderFailures_;
  uint64_t deviceRecreations_ = 0;
  uint64_t jobsSubmitted_ = 0;
  std::map<std::string, uint64_t> jobsFinished_;
};

}  // namespace cumulus::service
