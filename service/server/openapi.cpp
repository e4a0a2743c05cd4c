#include "service/server/openapi.hpp"

#include "core/request.hpp"
#include "core/version.hpp"
#include "service/server/jobs.hpp"

namespace cumulus::service {
namespace {

using ojson = nlohmann::ordered_json;

ojson errorResponse(const std::string& description) {
  return {{"description", description},
          {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Error"}}}}}}}};
}

ojson retryAfter() {
  return {{"description", "Seconds after which a retry may succeed."}, {"schema", {{"type", "integer"}, {"minimum", 1}}}};
}

ojson textResponse(const std::string& description, const std::string& mediaType, ojson schema) {
  return {{"description", description}, {"content", {{mediaType, {{"schema", std::move(schema)}}}}}};
}

ojson jsonResponse(const std::string& description, const std::string& schema) {
  return textResponse(description, "application/json", {{"$ref", "#/components/schemas/" + schema}});
}

ojson withRetryAfter(ojson response) {
  response["headers"] = {{"Retry-After", retryAfter()}};
  return response;
}

// The jobs API: paths and schemas.
void addJobs(ojson& paths, ojson& schemas) {
  const ojson idParameter = {{"name", "id"},
                             {"in", "path"},
                             {"required", true},
                             {"description", "The job's id (16 hexadecimal digits)."},
                             {"schema", {{"type", "string"}, {"pattern", "^[0-9a-f]{16}$"}}}};
  const ojson location = {{"Location", {{"description", "The job's URL, /v1/jobs/{id}."}, {"schema", {{"type", "string"}}}}}};
  ojson created = jsonResponse("The job is queued; poll its Location.", "Job");
  created["headers"] = location;
  ojson existing = jsonResponse("The Idempotency-Key was used with the same body: that job, not a new one.", "Job");
  existing["headers"] = location;
  paths["/v1/jobs"] = {
      {"post",
       {{"operationId", "createJob"},
        {"summary", "Queue a job: a frame, a panorama, a cube map or a sequence of frames"},
        {"description",
         "The job renders in the background on the render worker, one job at a time in the order they came; between "
         "its steps (a frame, a cube face) the worker first serves every waiting POST /v1/render, so a long job does "
         "not starve short frames. A panorama sets camera.kind 'equirect', a cube map 'cubemap'; a sequence renders "
         "frame i at clouds.time_s + i x time_step_s. The result's format is the request's output.format, with "
         "'both' giving EXR. Records and results are kept in the server's results directory: a restart keeps "
         "finished results and queues unfinished jobs again."},
        {"parameters",
         ojson::array({{{"name", "Idempotency-Key"},
                        {"in", "header"},
                        {"required", false},
                        {"description",
                         "1 to 255 printable ASCII characters (bare or as a quoted string). The same key with the same "
                         "body (compared in canonical form) returns the existing job with 200; with another body 422. "
                         "Keys are kept with their jobs, across restarts, until the job is deleted."},
                        {"schema", {{"type", "string"}, {"minLength", 1}, {"maxLength", 255}}}}})},
        {"requestBody",
         {{"required", true}, {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/JobRequest"}}}}}}}}},
        {"responses",
         {{"202", created},
          {"200", existing},
          {"400", errorResponse("Malformed JSON (with the byte position) or a malformed Idempotency-Key.")},
          {"413", errorResponse("The body is larger than the server's limit.")},
          {"415", errorResponse("The body is not application/json.")},
          {"422", errorResponse("The job breaks the schema (every bad field, request fields as request.*), its image is "
                                "over --max-job-pixels, or the Idempotency-Key was used with another body (field "
                                "Idempotency-Key).")},
          {"429", withRetryAfter(errorResponse("As many jobs are queued as --max-queued-jobs allows."))},
          {"503", errorResponse("The results directory cannot be used.")}}}}},
      {"get",
       {{"operationId", "listJobs"},
        {"summary", "Every job the server holds, oldest first"},
        {"responses", {{"200", jsonResponse("The jobs.", "JobList")}}}}}};
  paths["/v1/jobs/{id}"] = {
      {"parameters", ojson::array({idParameter})},
      {"get",
       {{"operationId", "getJob"},
        {"summary", "A job's state, progress and estimate of the time left"},
        {"responses", {{"200", jsonResponse("The job.", "Job")}, {"404", errorResponse("No such job.")}}}}},
      {"delete",
       {{"operationId", "deleteJob"},
        {"summary", "Cancel a queued or running job; delete a finished one with its files"},
        {"description", "A running job stops after its current step. Deleting a finished (or cancelled) job removes it "
                        "and its result; its Idempotency-Key can then be used again."},
        {"responses",
         {{"200", jsonResponse("Cancelled: the job, now in state 'cancelled'.", "Job")},
          {"204", {{"description", "Deleted with its files."}}},
          {"404", errorResponse("No such job.")}}}}}};
  paths["/v1/jobs/{id}/result"] = {
      {"parameters", ojson::array({idParameter})},
      {"get",
       {{"operationId", "getJobResult"},
        {"summary", "The result of a job that succeeded"},
        {"description",
         "One image for a frame, panorama or cube map (its media type), a ustar archive for a sequence (entries "
         "frame_0000.exr, ... in name order, mtime 0, uid and gid 0: the same frames give the same bytes)."},
        {"responses",
         {{"200",
           {{"description", "The file (Content-Disposition names it)."},
            {"content",
             {{"image/x-exr", {{"schema", {{"type", "string"}, {"contentMediaType", "image/x-exr"}}}}},
              {"image/png", {{"schema", {{"type", "string"}, {"contentMediaType", "image/png"}}}}},
              {"application/x-tar", {{"schema", {{"type", "string"}, {"contentMediaType", "application/x-tar"}}}}}}}}},
          {"404", errorResponse("No such job.")},
          {"409", withRetryAfter(errorResponse(
                      "The job has not succeeded: queued or running (Retry-After: the estimate of the time left), "
                      "failed or cancelled (no result); the body's 'job' is its status."))}}}}}};

  schemas["JobRequest"] = {
      {"type", "object"},
      {"additionalProperties", false},
      {"required", {"kind"}},
      {"properties",
       {{"kind",
         {{"type", "string"},
          {"enum", {"frame", "panorama", "cubemap", "sequence"}},
          {"description", "frame: the request as it is; panorama: camera.kind 'equirect'; cubemap: camera.kind "
                          "'cubemap' (a request naming another camera.kind is refused); sequence: 'frames' frames."}}},
        {"request", {{"$ref", "#/components/schemas/RenderRequest"}}},
        {"frames",
         {{"type", "integer"},
          {"minimum", 1},
          {"maximum", kMaxJobFrames},
          {"description", "Sequence only, required: the number of frames."}}},
        {"time_step_s",
         {{"type", "number"},
          {"minimum", -1e7},
          {"maximum", 1e7},
          {"description", "Sequence only, required: frame i renders at request.clouds.time_s + i x time_step_s (every "
                          "frame's time must lie in clouds.time_s's range)."}}}}}};
  const ojson nullableTime = {{"type", {"string", "null"}}, {"format", "date-time"}};
  schemas["Job"] = {
      {"type", "object"},
      {"required", {"id", "kind", "state", "progress", "steps_done", "steps_total", "created_at", "url"}},
      {"properties",
       {{"id", {{"type", "string"}}},
        {"kind", {{"type", "string"}, {"enum", {"frame", "panorama", "cubemap", "sequence"}}}},
        {"state", {{"type", "string"}, {"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}}},
        {"progress", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}, {"description", "steps_done / steps_total."}}},
        {"steps_done", {{"type", "integer"}}},
        {"steps_total",
         {{"type", "integer"}, {"description", "frames x steps per frame (1 for a perspective frame, 6 cube faces for "
                                               "a cube map or panorama)."}}},
        {"frames", {{"type", "integer"}}},
        {"format", {{"type", "string"}, {"enum", {"exr", "png"}}}},
        {"estimated_seconds_left",
         {{"type", {"number", "null"}},
          {"description", "While running: the time per step so far times the steps left; null before the first step "
                          "or while queued; 0 once succeeded."}}},
        {"created_at", {{"type", "string"}, {"format", "date-time"}}},
        {"started_at", nullableTime},
        {"finished_at", nullableTime},
        {"url", {{"type", "string"}}},
        {"idempotency_key", {{"type", "string"}}},
        {"error", {{"type", "string"}, {"description", "Failed: why."}}},
        {"result_url", {{"type", "string"}, {"description", "Succeeded: where the result is."}}},
        {"result_media_type", {{"type", "string"}}},
        {"result_bytes", {{"type", "integer"}}}}}};
  schemas["JobList"] = {{"type", "object"},
                        {"required", {"jobs"}},
                        {"properties", {{"jobs", {{"type", "array"}, {"items", {{"$ref", "#/components/schemas/Job"}}}}}}}};
}

}  // namespace

ojson openApiDocument() {
  ojson requestSchema = requestJsonSchema();
  // Inside an OpenAPI 3.1 document the dialect is the document's (jsonSchemaDialect below).
  requestSchema.erase("$schema");

  const ojson imageHeaders = {
      {"ETag", {{"description", "Hash of the canonical request (with the chosen format) and the renderer version."},
                {"schema", {{"type", "string"}}}}},
      {"X-Render-Time-Ms", {{"description", "Worker time of this render (render and encode), milliseconds."},
                            {"schema", {{"type", "number"}}}}},
      {"X-Queue-Time-Ms", {{"description", "Time the request waited for the worker, milliseconds."},
                           {"schema", {{"type", "number"}}}}},
      {"X-Cumulus-Version", {{"description", "Renderer name and version."}, {"schema", {{"type", "string"}}}}},
      {"X-Request-Id", {{"description", "Identifier of the request in the service log."}, {"schema", {{"type", "string"}}}}},
  };

  ojson render = {
      {"operationId", "render"},
      {"summary", "Render one image of a scene"},
      {"description",
       "The body is the scene JSON the CLI takes; every field is optional ({} is the default scene). The image is "
       "PNG (tone-mapped, sRGB) or OpenEXR (linear radiance): output.format 'png' or 'exr' decides; with 'both' (the "
       "default) the Accept header does (image/png or image/x-exr; anything else or none: PNG). The same request "
       "gives the same bytes, so the ETag is stable and If-None-Match answers 304."},
      {"parameters",
       ojson::array({{{"name", "If-None-Match"}, {"in", "header"}, {"required", false},
                      {"description", "An ETag of an earlier answer: 304 if this request would give the same image."},
                      {"schema", {{"type", "string"}}}},
                     {{"name", "X-Cumulus-Deadline-Ms"}, {"in", "header"}, {"required", false},
                      {"description", "Give up after this many milliseconds (at most the server's --deadline-ms)."},
                      {"schema", {{"type", "integer"}, {"minimum", 1}}}}})},
      {"requestBody",
       {{"required", true}, {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/RenderRequest"}}}}}}}}},
      {"responses",
       {{"200", {{"description", "The image."},
                 {"headers", imageHeaders},
                 {"content", {{"image/png", {{"schema", {{"type", "string"}, {"contentMediaType", "image/png"}}}}},
                              {"image/x-exr", {{"schema", {{"type", "string"}, {"contentMediaType", "image/x-exr"}}}}}}}}},
        {"304", {{"description", "Not modified: If-None-Match named this request's ETag."},
                 {"headers", {{"ETag", imageHeaders["ETag"]}}}}},
        {"400", errorResponse("Malformed JSON (with the byte position) or a bad header.")},
        {"406", errorResponse("Neither PNG nor EXR is acceptable per the Accept header, or output.format is not.")},
        {"413", errorResponse("The body is larger than the server's limit.")},
        {"415", errorResponse("The body is not application/json.")},
        {"422", errorResponse("The scene breaks the schema or a limit: every bad field with the rule it broke.")},
        {"429", {{"description", "The render queue is full."},
                 {"headers", {{"Retry-After", retryAfter()}}},
                 {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Error"}}}}}}}}},
        {"500", errorResponse("The render failed (e.g. the device was lost); the service recreates its device.")},
        {"503", {{"description", "Not ready yet (tables loading), shutting down, or the deadline passed."},
                 {"headers", {{"Retry-After", retryAfter()}}},
                 {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Error"}}}}}}}}}}},
  };

  ojson status = {{"type", "object"},
                  {"properties", {{"status", {{"type", "string"}}}, {"reason", {{"type", "string"}}}}},
                  {"required", {"status"}}};
  auto get = [&](const std::string& id, const std::string& summary, ojson responses) {
    return ojson{{"get", {{"operationId", id}, {"summary", summary}, {"responses", std::move(responses)}}}};
  };
  ojson paths = {
      {"/v1/render", {{"post", render}}},
      {"/healthz", get("healthz", "The process is alive",
                       {{"200", textResponse("Alive.", "application/json", {{"$ref", "#/components/schemas/Status"}})}})},
      {"/readyz", get("readyz", "The device is up and the precomputed tables are loaded",
                      {{"200", textResponse("Ready.", "application/json", {{"$ref", "#/components/schemas/Status"}})},
                       {"503", {{"description", "Not ready, with the reason."},
                                {"headers", {{"Retry-After", retryAfter()}}},
                                {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Status"}}}}}}}}}})},
      {"/metrics", get("metrics", "Prometheus metrics",
                       {{"200", textResponse("Text exposition format 0.0.4.", "text/plain", {{"type", "string"}})}})},
      {"/openapi.json", get("openapi", "This document",
                            {{"200", textResponse("OpenAPI 3.1.", "application/json", {{"type", "object"}})}})},
  };

  ojson schemas = ojson::object();
  addJobs(paths, schemas);

  ojson errorSchema = {
      {"type", "object"},
      {"properties",
       {{"status", {{"type", "integer"}, {"description", "The HTTP status, repeated."}}},
        {"error", {{"type", "string"}, {"description", "What went wrong, for people."}}},
        {"position", {{"type", "integer"}, {"description", "400 malformed JSON: 0-based byte offset of the character where parsing failed."}}},
        {"errors",
         {{"type", "array"},
          {"description", "422: every bad field with the rule it broke."},
          {"items",
           {{"type", "object"},
            {"properties", {{"field", {{"type", "string"}}}, {"rule", {{"type", "string"}}}}},
            {"required", {"field", "rule"}}}}}},
        {"job", {{"$ref", "#/components/schemas/Job"}, {"description", "Jobs: the job the error is about."}}},
        {"request_id", {{"type", "string"}}}}},
      {"required", {"status", "error"}}};

  return {{"openapi", "3.1.0"},
          {"jsonSchemaDialect", "https://json-schema.org/draft/2020-12/schema"},
          {"info",
           {{"title", "Cumulus render service"},
            {"version", kVersion},
            {"description", "Physically based sky and cumulus clouds, rendered headless with Vulkan. One GPU worker, a "
                            "bounded queue of frames and a queue of background jobs; errors are JSON."}}},
          {"servers", ojson::array({{{"url", "http://127.0.0.1:8080"}}})},
          {"paths", std::move(paths)},
          {"components", {{"schemas", [&] {
             ojson all = {{"RenderRequest", std::move(requestSchema)}, {"Error", errorSchema}, {"Status", status}};
             for (auto it = schemas.begin(); it != schemas.end(); ++it) all[it.key()] = it.value();
             return all;
           }()}}}};
}

}  // namespace cumulus::service
