// cumulus-server: the HTTP render service. A separate binary rather than a `cumulus serve`
// command: the CLI stays a one-shot tool without network code or long-lived threads, and the
// server has its own configuration (flags and environment) and signal handling.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <pthread.h>
#include <thread>

#include "common/log.hpp"
#include "common/memory.hpp"
#include "core/version.hpp"
#include "service/server/server.hpp"

int main(int argc, char** argv) {
  using namespace cumulus;
  keepLargeAllocationsInTheHeap();  // a speed setting only: the service works the same without it
  auto config = service::parseServerConfig(std::vector<std::string>(argv + 1, argv + argc), [](const char* name) {
    return std::getenv(name);
  });
  if (!config) {
    if (config.error().kind == ErrorKind::NotFound) {
      std::printf("%s", service::serverUsage());
      return 0;
    }
    std::fprintf(stderr, "cumulus-server: %s\n\n%s", config.error().message.c_str(), service::serverUsage());
    return 2;
  }
  // SIGTERM and SIGINT are blocked in every thread and taken by one waiting thread (sigwait), so
  // no work happens in a signal handler. Blocked before any thread starts, which inherit the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a client closing early must not kill the process

  auto svc = service::Service::create(*config, service::rendererOptions(*config));
  auto port = svc->bind();
  if (!port) {
    std::fprintf(stderr, "cumulus-server: %s\n", port.error().message.c_str());
    svc->shutdown();
    return 1;
  }
  std::fprintf(stderr, "cumulus-server: %s listening on http://%s:%d (readyz once the tables are loaded); job results in %s\n",
               kRendererName, config->address.c_str(), *port, svc->config().resultsDir.c_str());

  std::thread signalThread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    std::fprintf(stderr, "cumulus-server: %s: no new connections; finishing the requests in flight\n",
                 sig == SIGTERM ? "SIGTERM" : "SIGINT");
    svc->shutdown();
  });
  svc->run();  // returns after shutdown() once everything accepted is answered
  // run() can also end without a signal (the listener failed); wake the signal thread then.
  pthread_kill(signalThread.native_handle(), SIGTERM);
  signalThread.join();
  std::fprintf(stderr, "cumulus-server: stopped\n");
  return 0;
}
