#include "service/server/openapi.hpp"

#include "core/request.hpp"
#include "core/version.hpp"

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
        {"request_id", {{"type", "string"}}}}},
      {"required", {"status", "error"}}};

  return {{"openapi", "3.1.0"},
          {"jsonSchemaDialect", "https://json-schema.org/draft/2020-12/schema"},
          {"info",
           {{"title", "Cumulus render service"},
            {"version", kVersion},
            {"description", "Physically based sky and cumulus clouds, rendered headless with Vulkan. One GPU worker, a "
                            "bounded queue; errors are JSON."}}},
          {"servers", ojson::array({{{"url", "http://127.0.0.1:8080"}}})},
          {"paths", std::move(paths)},
          {"components",
           {{"schemas", {{"RenderRequest", std::move(requestSchema)}, {"Error", errorSchema}, {"Status", status}}}}}};
}

}  // namespace cumulus::service
