// cumulus_serve_bench: load on a running cumulus-server. N concurrent clients (keep-alive
// connections) each send requests of one scene until the total is reached; prints latency
// p50/p95 (client side, whole request) and throughput for each client count. A measurement,
// not a test: figures depend on the machine and whatever else runs on it.
//
//   cumulus_serve_bench --url http://127.0.0.1:8080 --scene scene.json --clients 1,2,4
//       --requests 20 [--accept image/png] [--warmup 2]
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/files.hpp"

namespace {

using Clock = std::chrono::steady_clock;

const char* kUsage =
    "usage: cumulus_serve_bench --scene FILE [--url http://127.0.0.1:8080] [--clients 1,2,4] [--requests 20]\n"
    "                           [--accept MEDIA-TYPE] [--warmup 2]\n";

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p of the samples at or below it.
  size_t rank = size_t(std::ceil(p * double(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

int usage(const std::string& why) {
  std::fprintf(stderr, "cumulus_serve_bench: %s\n%s", why.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> opt = {{"--url", "http://127.0.0.1:8080"}, {"--clients", "1,2,4"},
                                             {"--requests", "20"},               {"--accept", ""},
                                             {"--warmup", "2"},                  {"--scene", ""}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (!opt.count(a)) return usage("unknown option " + a);
    if (i + 1 >= argc) return usage(a + " needs a value");
    opt[a] = argv[++i];
  }
  if (opt["--scene"].empty()) return usage("--scene FILE is required");
  auto scene = cumulus::readFileText(opt["--scene"]);
  if (!scene) return usage(scene.error().message);
  const int requests = std::atoi(opt["--requests"].c_str());
  const int warmup = std::atoi(opt["--warmup"].c_str());
  if (requests < 1) return usage("--requests must be a positive integer");
  std::vector<int> clientCounts;
  {
    std::stringstream ss(opt["--clients"]);
    std::string item;
    while (std::getline(ss, item, ','))
      if (int n = std::atoi(item.c_str()); n > 0 && n <= 256) clientCounts.push_back(n);
      else return usage("--clients must be a list of integers in [1, 256]");
  }
  httplib::Headers headers;
  if (!opt["--accept"].empty()) headers.emplace("Accept", opt["--accept"]);
  const std::string url = opt["--url"];
  auto makeClient = [&] {
    httplib::Client c(url);
    c.set_read_timeout(600, 0);
    c.set_keep_alive(true);
    return c;
  };

  // Warm-up: the first renders of a scene build pipelines and per-scene tables.
  {
    auto c = makeClient();
    for (int i = 0; i < warmup; ++i) {
      auto r = c.Post("/v1/render", headers, *scene, "application/json");
      if (!r || r->status != 200)
        return usage("warm-up request failed: " + (r ? std::to_string(r->status) + " " + r->body : httplib::to_string(r.error())));
    }
  }
  std::printf("%-8s %9s %9s %9s %11s %9s %s\n", "clients", "requests", "p50_ms", "p95_ms", "req_per_s", "errors",
              "bytes/response");
  for (int clients : clientCounts) {
    std::atomic<int> next{0}, errors{0};
    std::atomic<size_t> bytes{0};
    std::vector<std::vector<double>> latencies(static_cast<size_t>(clients));
    const auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int k = 0; k < clients; ++k)
      threads.emplace_back([&, k] {
        auto c = makeClient();
        while (next.fetch_add(1) < requests) {
          const auto s = Clock::now();
          auto r = c.Post("/v1/render", headers, *scene, "application/json");
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - s).count();
          if (!r || r->status != 200) {
            ++errors;
            continue;
          }
          bytes = r->body.size();
          latencies[size_t(k)].push_back(ms);
        }
      });
    for (auto& t : threads) t.join();
    const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    std::vector<double> all;
    for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
    std::printf("%-8d %9d %9.1f %9.1f %11.2f %9d %zu\n", clients, requests, percentile(all, 0.5), percentile(all, 0.95),
                double(all.size()) / wall_s, errors.load(), bytes.load());
  }
  return 0;
}
