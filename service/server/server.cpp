#include "service/server/server.hpp"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>

#include "common/hash.hpp"
#include "common/log.hpp"
#include "core/version.hpp"
#include "service/server/openapi.hpp"

namespace cumulus::service {
namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

// Routes and the methods each answers; every other method gets 405 with Allow.
struct Route {
  const char* path;     // as documented, and the metric label
  const char* pattern;  // httplib's (ECMAScript) regex of the path
  const char* methods;  // the methods it answers, as in Allow
};
constexpr Route kRoutes[] = {{"/v1/render", "/v1/render", "POST"},
                             {"/v1/jobs", "/v1/jobs", "GET, POST"},
                             {"/v1/jobs/{id}", "/v1/jobs/([^/]+)", "GET, DELETE"},
                             {"/v1/jobs/{id}/result", "/v1/jobs/([^/]+)/result", "GET"},
                             {"/healthz", "/healthz", "GET"},
                             {"/readyz", "/readyz", "GET"},
                             {"/metrics", "/metrics", "GET"},
                             {"/openapi.json", "/openapi\\.json", "GET"}};

// The route a path belongs to: its documented path, or "unmatched" (bounded metric labels).
std::string routeOf(const std::string& path) {
  static const std::vector<std::regex> patterns = [] {
    std::vector<std::regex> v;
    for (const auto& r : kRoutes) v.emplace_back(r.pattern);
    return v;
  }();
  for (size_t i = 0; i < patterns.size(); ++i)
    if (std::regex_match(path, patterns[i])) return kRoutes[i].path;
  return "unmatched";
}

bool allows(const Route& r, const std::string& method) {
  std::stringstream ss(r.methods);
  std::string m;
  while (std::getline(ss, m, ','))
    if (m.substr(m.find_first_not_of(' ')) == method) return true;
  return false;
}

// Per-request context kept from pre-routing to the logger. httplib serves a connection's
// requests one after another on one thread, so a thread-local is the request's own.
struct RequestContext {
  Clock::time_point start;
  std::string id;
  std::string route;  // a kRoutes path or "unmatched": bounded metric labels
  bool counted = false;  // in cumulus_http_requests_total
};
thread_local RequestContext tRequest;
std::atomic<uint64_t> gNextRequestId{1};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(trim(item));
  return out;
}

void sendJson(httplib::Response& res, int status, const ojson& body) {
  res.status = status;
  res.set_content(body.dump(2) + "\n", "application/json");
}

void sendError(httplib::Response& res, int status, const std::string& message, ojson extra = ojson::object()) {
  ojson body = {{"status", status}, {"error", message}};
  for (auto it = extra.begin(); it != extra.end(); ++it) body[it.key()] = it.value();
  body["request_id"] = res.get_header_value("X-Request-Id");
  sendJson(res, status, body);
}

// 422 with every bad field and the rule it broke.
void sendFieldErrors(httplib::Response& res, const std::vector<FieldError>& errors, const std::string& what) {
  ojson list = ojson::array();
  for (const auto& e : errors) list.push_back({{"field", e.field}, {"rule", e.rule}});
  sendError(res, 422, what + " breaks the schema (" + std::to_string(errors.size()) + " field" +
                          (errors.size() == 1 ? "" : "s") + ")",
            {{"errors", list}});
}

// The body as JSON, or false with the answer sent: 415 for another media type, 400 (with the
// byte position) for malformed JSON.
bool parseJsonBody(const httplib::Request& req, httplib::Response& res, json& body) {
  if (req.has_header("Content-Type")) {
    std::string type = lower(req.get_header_value("Content-Type"));
    type = trim(type.substr(0, type.find(';')));
    if (type != "application/json" && !(type.size() > 5 && type.compare(type.size() - 5, 5, "+json") == 0)) {
      sendError(res, 415, "the body must be application/json, not " + type.substr(0, 100));
      return false;
    }
  }
  try {
    body = json::parse(req.body);
    return true;
  } catch (const json::parse_error& e) {
    // nlohmann counts the failing character from 1; the body reports its 0-based byte offset.
    sendError(res, 400, std::string("malformed JSON: ") + e.what(), {{"position", e.byte == 0 ? 0 : e.byte - 1}});
  } catch (const json::exception& e) {  // e.g. a number beyond the range of a double
    sendError(res, 400, std::string("malformed JSON: ") + e.what());
  }
  return false;
}

const char* statusText(int status) {
  switch (status) {
    case 400: return "bad request";
    case 404: return "not found";
    case 405: return "method not allowed";
    case 409: return "conflict";
    case 408: return "request timeout";
    case 413: return "payload too large";
    case 414: return "URI too long";
    case 500: return "internal error";
    default: return "error";
  }
}

constexpr size_t kMaxIdempotencyKeyBytes = 255;

int retryAfterSeconds(double ms) { return std::max(1, int(std::ceil(ms / 1000.0))); }

std::string fmtMs(double ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", ms);
  return buf;
}

}  // namespace

std::optional<OutputFormat> negotiateFormat(const std::string& outputFormat, const std::string& accept) {
  std::vector<std::pair<std::string, bool>> ranges;  // media range, acceptable (q > 0)
  for (const auto& item : splitList(lower(accept))) {
    if (item.empty()) continue;
    const auto semi = item.find(';');
    const std::string type = trim(item.substr(0, semi));
    bool acceptable = true;
    if (semi != std::string::npos) {
      for (const auto& param : splitList(item.substr(semi + 1)))
        if (param.rfind("q=", 0) == 0) acceptable = std::atof(param.c_str() + 2) > 0.0;
    }
    ranges.emplace_back(type, acceptable);
  }
  auto admits = [&](OutputFormat f) {
    if (ranges.empty()) return true;
    const std::string type = mediaType(f);
    // The most specific range decides (RFC 9110 12.5.1): exact type, then image/*, then */*.
    for (const std::string& r : {type, std::string("image/*"), std::string("*/*")})
      for (const auto& [range, ok] : ranges)
        if (range == r) return ok;
    return false;
  };
  if (outputFormat == "png" || outputFormat == "exr") {
    const OutputFormat f = outputFormat == "png" ? OutputFormat::Png : OutputFormat::Exr;
    return admits(f) ? std::optional(f) : std::nullopt;
  }
  // "both": the caller's first explicitly named type, else PNG (the preview format).
  for (const auto& [range, ok] : ranges) {
    if (ok && range == mediaType(OutputFormat::Png)) return OutputFormat::Png;
    if (ok && range == mediaType(OutputFormat::Exr)) return OutputFormat::Exr;
  }
  if (admits(OutputFormat::Png)) return OutputFormat::Png;
  if (admits(OutputFormat::Exr)) return OutputFormat::Exr;
  return std::nullopt;
}

std::string requestEtag(const RenderRequest& request) {
  return "\"" + Hasher().str(canonicalJson(request).dump()).str(kRendererName).hex() + "\"";
}

std::unique_ptr<Service> Service::create(const ServerConfig& config, const RendererOptions& renderer, Hooks hooks) {
  std::unique_ptr<Service> s(new Service());
  s->config_ = config;
  if (s->config_.resultsDir.empty()) s->config_.resultsDir = defaultResultsDir([](const char* n) { return std::getenv(n); });
  WorkerOptions wo;
  wo.renderer = renderer;
  wo.queueDepth = config.queueDepth;
  wo.beforeRender = std::move(hooks.beforeRender);
  s->worker_ = std::make_unique<RenderWorker>(std::move(wo), s->metrics_);
  s->worker_->start();
  JobStoreOptions jo;
  jo.dir = s->config_.resultsDir;
  jo.maxQueued = config.maxQueuedJobs;
  jo.afterStep = std::move(hooks.afterJobStep);
  s->jobs_ = std::make_unique<JobStore>(std::move(jo), *s->worker_, s->metrics_);
  s->http_ = std::make_unique<httplib::Server>();
  // httplib listens with a backlog of 5, compiled into Debian's library: a burst of clients
  // overflows it and their connections stall until the kernel retries, past the clients' read
  // timeouts. The listening socket is kept here and its backlog raised once bound (listen() on a
  // listening socket updates the backlog). SO_REUSEADDR only, not httplib's SO_REUSEPORT: a
  // second server on a port in use must fail to bind, not share it.
  Service* raw = s.get();
  s->http_->set_socket_options([raw](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    raw->listenSocket_ = int(sock);
  });
  s->setUpRoutes();
  return s;
}

Service::~Service() {
  shutdown();
  worker_->stop();
}

Result<int> Service::bind() {
  int port = config_.port;
  if (port == 0) {
    port = http_->bind_to_any_port(config_.address);
    if (port <= 0) return makeError(ErrorKind::Io, "cannot bind " + config_.address + " on any port");
  } else if (!http_->bind_to_port(config_.address, config_.port)) {
    return makeError(ErrorKind::Io, "cannot bind " + config_.address + ":" + std::to_string(config_.port) +
                                        " (in use, or not an address of this machine)");
  }
  if (listenSocket_ >= 0 && ::listen(listenSocket_, kListenBacklog) != 0)
    log::warn("cannot raise the listen backlog; bursts of connections may stall");
  if (Status jobs = jobs_->health(); !jobs) return jobs.error();
  return port;
}

void Service::run() {
  http_->listen_after_bind();
  // The listener is closed and every accepted connection answered; renders still queued
  // belong to requests that gave up waiting, so the worker only has to finish its current one.
  worker_->stop();
}

void Service::shutdown() { http_->stop(); }

void Service::setUpRoutes() {
  httplib::Server& svr = *http_;
  const int threads = config_.httpThreads;
  svr.new_task_queue = [threads] { return new httplib::ThreadPool(size_t(threads)); };
  svr.set_payload_max_length(config_.maxBodyBytes);
  svr.set_read_timeout(10, 0);  // a client that stops sending mid-request frees its thread
  svr.set_keep_alive_max_count(100);

  svr.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    tRequest.start = Clock::now();
    tRequest.id = toHex64(gNextRequestId.fetch_add(1)).substr(8);
    tRequest.route = routeOf(req.path);
    res.set_header("X-Request-Id", tRequest.id);
    res.set_header("X-Cumulus-Version", kRendererName);
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // Called for every status >= 400: ours already carry a JSON body; httplib's own (404, 413,
  // 400 for an unparsable request) get one here.
  svr.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    if (res.status == 404) {
      sendError(res, 404, "no route " + req.method + " " + req.path.substr(0, 256) + "; see /openapi.json");
    } else if (res.status == 413) {
      metrics_.countRejection("body_size");
      sendError(res, 413, "the body is larger than " + std::to_string(config_.maxBodyBytes) + " bytes");
    } else {
      sendError(res, res.status, statusText(res.status));
    }
    return httplib::Server::HandlerResponse::Handled;
  }));

  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    log::error("unhandled exception in a request handler: " + what);
    sendError(res, 500, "internal error: " + what);
  });

  // Counted before the response is written (httplib calls the logger only after it is sent): a
  // client that reads /metrics after its answer then always sees its request counted. The
  // logger counts what did not pass here.
  auto count = [this](const httplib::Request& req, const httplib::Response& res) {
    if (tRequest.counted) return;
    if (tRequest.id.empty()) {  // httplib refused the request before routing (unparsable)
      tRequest.start = Clock::now();
      tRequest.id = toHex64(gNextRequestId.fetch_add(1)).substr(8);
      tRequest.route = "unmatched";
    }
    metrics_.countRequest(tRequest.route, req.method.substr(0, 16), res.status);
    tRequest.counted = true;
  };
  svr.set_post_routing_handler([count](const httplib::Request& req, httplib::Response& res) { count(req, res); });

  svr.set_logger([this, count](const httplib::Request& req, const httplib::Response& res) {
    count(req, res);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - tRequest.start).count();
    if (!config_.quiet) {
      const size_t bytes = res.body.empty() ? res.content_length_ : res.body.size();  // a streamed file: its length
      ojson line = {{"event", "request"},       {"id", tRequest.id},     {"method", req.method.substr(0, 16)},
                    {"path", req.path.substr(0, 256)}, {"status", res.status}, {"bytes", bytes},
                    {"ms", std::round(ms * 1000.0) / 1000.0}, {"remote", req.remote_addr}};
      if (res.has_header("X-Render-Time-Ms")) line["render_ms"] = std::atof(res.get_header_value("X-Render-Time-Ms").c_str());
      std::fprintf(stderr, "%s\n", line.dump(-1, ' ', false, json::error_handler_t::replace).c_str());
    }
    tRequest.id.clear();
    tRequest.counted = false;
  });

  svr.Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    sendJson(res, 200, {{"status", "alive"}, {"version", kRendererName}});
  });

  svr.Get("/readyz", [this](const httplib::Request&, httplib::Response& res) {
    if (worker_->ready()) return sendJson(res, 200, {{"status", "ready"}});
    res.set_header("Retry-After", "1");
    sendJson(res, 503, {{"status", "not ready"}, {"reason", worker_->notReadyReason()}});
  });

  svr.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(metrics_.render(worker_->gauges(), jobs_->gauges()), "text/plain; version=0.0.4; charset=utf-8");
  });

  const std::string openapi = openApiDocument().dump(2) + "\n";
  svr.Get("/openapi\\.json", [openapi](const httplib::Request&, httplib::Response& res) {
    res.set_content(openapi, "application/json");
  });

  svr.Post("/v1/render", [this](const httplib::Request& req, httplib::Response& res) {
    json body;
    if (!parseJsonBody(req, res, body)) return;
    ParseOutcome parsed = parseRequest(body);
    RenderRequest& request = parsed.request;
    // The pixel limit is checked before anything is queued, so an oversized image costs nothing.
    const bool sizeValid = std::none_of(parsed.errors.begin(), parsed.errors.end(), [](const FieldError& e) {
      return e.field == "output.width" || e.field == "output.height";
    });
    const int64_t pixels = int64_t(request.output.width) * request.output.height;
    if (sizeValid && pixels > config_.maxPixels) {
      metrics_.countRejection("pixels");
      parsed.errors.push_back({"output.width", "output.width x output.height must be at most " +
                                                   std::to_string(config_.maxPixels) + " pixels on this server; " +
                                                   std::to_string(request.output.width) + " x " +
                                                   std::to_string(request.output.height) + " = " + std::to_string(pixels)});
    }
    if (!parsed.errors.empty()) return sendFieldErrors(res, parsed.errors, "the request");
    const auto format = negotiateFormat(request.output.format, req.get_header_value("Accept"));
    if (!format)
      return sendError(res, 406, "output.format \"" + request.output.format +
                                     "\" gives no image the Accept header admits (image/png, image/x-exr)");
    request.output.format = toString(*format);

    int deadlineMs = config_.deadlineMs;
    if (req.has_header("X-Cumulus-Deadline-Ms")) {
      const std::string v = req.get_header_value("X-Cumulus-Deadline-Ms");
      char* end = nullptr;
      const long d = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || d < 1)
        return sendError(res, 400, "X-Cumulus-Deadline-Ms must be a positive integer of milliseconds, got '" +
                                       v.substr(0, 40) + "'");
      deadlineMs = int(std::min<long>(d, config_.deadlineMs));
    }

    const std::string etag = requestEtag(request);
    res.set_header("ETag", etag);
    if (req.has_header("If-None-Match")) {
      for (std::string tag : splitList(req.get_header_value("If-None-Match"))) {
        if (tag.rfind("W/", 0) == 0) tag = tag.substr(2);
        if (tag == etag || tag == "*") {
          res.status = 304;
          return;
        }
      }
    }

    auto frame = std::make_shared<FrameTask>();
    frame->request = request;
    frame->format = *format;
    frame->enqueued = Clock::now();
    frame->deadline = frame->enqueued + std::chrono::milliseconds(deadlineMs);
    std::future<FrameResult> done = frame->promise.get_future();
    switch (worker_->submit(frame)) {
      case RenderWorker::Submit::Queued: break;
      case RenderWorker::Submit::QueueFull: {
        metrics_.countRejection("queue_full");
        const auto g = worker_->gauges();
        res.set_header("Retry-After", std::to_string(retryAfterSeconds(double(g.queued + 1) * worker_->meanRenderMs())));
        return sendError(res, 429, "the render queue is full (" + std::to_string(g.capacity) + " waiting); retry later");
      }
      case RenderWorker::Submit::NotReady:
        metrics_.countRejection("not_ready");
        res.set_header("Retry-After", "1");
        return sendError(res, 503, "not ready: " + worker_->notReadyReason());
      case RenderWorker::Submit::Stopping:
        metrics_.countRejection("stopping");
        res.set_header("Retry-After", "1");
        return sendError(res, 503, "the service is shutting down");
    }
    if (done.wait_until(frame->deadline) != std::future_status::ready) {
      frame->abandoned = true;
      metrics_.countRejection("deadline");
      res.set_header("Retry-After", std::to_string(retryAfterSeconds(worker_->meanRenderMs())));
      return sendError(res, 503, "the deadline of " + std::to_string(deadlineMs) + " ms passed before the image was ready");
    }
    FrameResult result = done.get();
    if (result.error) {
      if (result.expired) {
        metrics_.countRejection("deadline");
        res.set_header("Retry-After", "1");
        return sendError(res, 503, result.error->message);
      }
      if (result.error->kind == ErrorKind::InvalidArgument) return sendError(res, 422, result.error->message);
      return sendError(res, 500, std::string("render failed (") + toString(result.error->kind) + "): " + result.error->message,
                       {{"kind", toString(result.error->kind)}});
    }
    res.set_header("X-Render-Time-Ms", fmtMs(result.render_ms));
    res.set_header("X-Queue-Time-Ms", fmtMs(result.queue_ms));
    res.status = 200;
    res.body.assign(reinterpret_cast<const char*>(result.bytes.data()), result.bytes.size());
    res.set_header("Content-Type", mediaType(*format));
  });

  setUpJobRoutes();

  // Known paths with another method: 405 naming the methods that work; OPTIONS: 204 with Allow.
  for (const auto& r : kRoutes) {
    const std::string allow = std::string(r.methods) + (allows(r, "GET") ? ", HEAD" : "") + ", OPTIONS";
    const std::string pattern = r.pattern;
    const std::string path = r.path;
    auto notAllowed = [allow, path](const httplib::Request& req, httplib::Response& res) {
      res.set_header("Allow", allow);
      sendError(res, 405, req.method + " is not allowed on " + path + "; allowed: " + allow);
    };
    if (!allows(r, "GET")) svr.Get(pattern, notAllowed);
    if (!allows(r, "POST")) svr.Post(pattern, notAllowed);
    svr.Put(pattern, notAllowed);
    svr.Patch(pattern, notAllowed);
    if (!allows(r, "DELETE")) svr.Delete(pattern, notAllowed);
    svr.Options(pattern, [allow](const httplib::Request&, httplib::Response& res) {
      res.set_header("Allow", allow);
      res.status = 204;
    });
  }
}

void Service::setUpJobRoutes() {
  httplib::Server& svr = *http_;

  svr.Post("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) {
    std::string key;
    if (req.has_header("Idempotency-Key")) {
      key = trim(req.get_header_value("Idempotency-Key"));
      // A structured-field string ("...") as the IETF draft writes it, or the bare token.
      if (key.size() >= 2 && key.front() == '"' && key.back() == '"') key = key.substr(1, key.size() - 2);
      const bool printable = std::all_of(key.begin(), key.end(), [](char c) { return c >= 0x20 && c <= 0x7e; });
      if (key.empty() || key.size() > kMaxIdempotencyKeyBytes || !printable)
        return sendError(res, 400, "Idempotency-Key must be 1 to " + std::to_string(kMaxIdempotencyKeyBytes) +
                                       " printable ASCII characters");
    }
    json body;
    if (!parseJsonBody(req, res, body)) return;
    JobSpecOutcome parsed = parseJobSpec(body, config_.maxJobPixels);
    if (!parsed.errors.empty()) {
      if (std::any_of(parsed.errors.begin(), parsed.errors.end(), [](const FieldError& e) {
            return e.field == "request.output.width" && e.rule.find("pixels for a job") != std::string::npos;
          }))
        metrics_.countRejection("pixels");
      return sendFieldErrors(res, parsed.errors, "the job");
    }
    JobStore::SubmitOutcome out = jobs_->submit(parsed.spec, key);
    switch (out.what) {
      case JobStore::Submitted::Created:
      case JobStore::Submitted::Existing:
        res.set_header("Location", "/v1/jobs/" + out.id);
        return sendJson(res, out.what == JobStore::Submitted::Created ? 202 : 200, out.status);
      case JobStore::Submitted::KeyConflict:
        return sendError(res, 422, "Idempotency-Key " + out.error,
                         {{"errors", ojson::array({{{"field", "Idempotency-Key"}, {"rule", out.error}}})}, {"job", out.status}});
      case JobStore::Submitted::QueueFull: {
        metrics_.countRejection("jobs_queue_full");
        res.set_header("Retry-After", std::to_string(retryAfterSeconds(out.retryAfter_s * 1000.0)));
        return sendError(res, 429, "the job queue is full (" + std::to_string(config_.maxQueuedJobs) + " waiting); retry later");
      }
      case JobStore::Submitted::Unavailable:
        metrics_.countRejection("jobs_unavailable");
        return sendError(res, 503, "jobs are unavailable: " + out.error);
    }
  });

  svr.Get("/v1/jobs", [this](const httplib::Request&, httplib::Response& res) { sendJson(res, 200, jobs_->list()); });

  auto noJob = [](httplib::Response& res, const std::string& id) {
    sendError(res, 404, "no job '" + id.substr(0, 64) + "' (finished jobs stay until deleted)");
  };

  svr.Get("/v1/jobs/([^/]+)", [this, noJob](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    if (auto status = jobs_->status(id)) return sendJson(res, 200, *status);
    noJob(res, id);
  });

  svr.Delete("/v1/jobs/([^/]+)", [this, noJob](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    ojson status;
    switch (jobs_->remove(id, &status)) {
      case JobStore::Removed::Cancelled: return sendJson(res, 200, status);
      case JobStore::Removed::Deleted: res.status = 204; return;
      case JobStore::Removed::NotFound: return noJob(res, id);
    }
  });

  svr.Get("/v1/jobs/([^/]+)/result", [this, noJob](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    auto result = jobs_->result(id);
    if (!result) return noJob(res, id);
    if (result->state != JobState::Succeeded) {
      const bool later = !finished(result->state);
      if (later) res.set_header("Retry-After", std::to_string(retryAfterSeconds(result->retryAfter_s * 1000.0)));
      return sendError(res, 409,
                       "job " + id + " is " + toString(result->state) +
                           (later ? "; its result is ready once it has succeeded" : " and has no result"),
                       {{"job", result->status}});
    }
    // Streamed from the file, opened now: a DELETE meanwhile unlinks it but this answer completes.
    auto file = std::make_shared<std::ifstream>(result->path, std::ios::binary);
    std::error_code ec;
    const uint64_t size = std::filesystem::file_size(result->path, ec);
    if (!*file || ec) return noJob(res, id);
    res.set_header("Content-Disposition", "attachment; filename=\"" + result->downloadName + "\"");
    res.set_content_provider(size_t(size), result->mediaType,
                             [file](size_t offset, size_t length, httplib::DataSink& sink) {
                               std::vector<char> buffer(std::min<size_t>(length, 1 << 20));
                               file->seekg(std::streamoff(offset));
                               file->read(buffer.data(), std::streamsize(buffer.size()));
                               const auto n = size_t(file->gcount());
                               if (n == 0) return false;
                               return sink.write(buffer.data(), n);
                             });
  });
}

}  // namespace cumulus::service
