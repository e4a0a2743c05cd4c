#pragma once
// A real cumulus-server Service on an ephemeral loopback port, for the server and jobs tests.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include <httplib.h>

#include "gpu_fixture.hpp"
#include "service/server/server.hpp"

namespace cumulus::test {

// The LUT cache the golden fixture fills (the reference-particle tables take ~40 s to compute).
inline const std::string& serviceLutCache() {
  static const std::string dir = (std::filesystem::path(CUMULUS_TEST_OUT_DIR) / "lut-cache").string();
  return dir;
}

// Small limits, quiet, any free port; `resultsDir` empty: the server's default (which it only
// creates for a job).
inline service::ServerConfig serviceConfig(const std::filesystem::path& resultsDir = {}) {
  service::ServerConfig c;
  c.port = 0;
  c.cacheDir = serviceLutCache();
  c.maxBodyBytes = 64 * 1024;
  c.maxPixels = 1280 * 720;
  c.quiet = true;
  if (!resultsDir.empty()) c.resultsDir = resultsDir.string();
  return c;
}

inline RendererOptions serviceRenderer() {
  RendererOptions r;
  r.vulkan = validatedOptions();
  r.cacheDir = serviceLutCache();
  return r;
}

// A Service serving on its own thread for the lifetime of the object; on destruction (a graceful
// shutdown) every validation message its worker saw fails the test.
class RunningService {
 public:
  explicit RunningService(const service::ServerConfig& config = serviceConfig(), service::Service::Hooks hooks = {}) {
    svc_ = service::Service::create(config, serviceRenderer(), std::move(hooks));
    auto port = svc_->bind();
    if (!port) {
      ADD_FAILURE() << port.error().message;
      return;
    }
    port_ = *port;
    thread_ = std::thread([this] { svc_->run(); });
    waitReady();
  }
  ~RunningService() {
    svc_->shutdown();
    if (thread_.joinable()) thread_.join();
    for (const auto& m : svc_->worker().validationMessages()) ADD_FAILURE() << "validation: " << m;
  }
  RunningService(const RunningService&) = delete;
  RunningService& operator=(const RunningService&) = delete;

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(120, 0);
    return c;
  }
  int port() const { return port_; }
  service::Service& service() { return *svc_; }
  void waitReady() {
    for (int i = 0; i < 600; ++i) {
      auto r = client().Get("/readyz");
      if (r && r->status == 200) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "the service did not become ready in 30 s";
  }

 private:
  std::unique_ptr<service::Service> svc_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace cumulus::test
