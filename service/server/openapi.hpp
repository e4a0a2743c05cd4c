#pragma once
// The OpenAPI 3.1 description of the service. The request body schema is requestJsonSchema()
// itself, the one the validator is built from, so the document cannot drift from what
// POST /v1/render accepts.
#include <nlohmann/json.hpp>

namespace cumulus::service {

nlohmann::ordered_json openApiDocument();

}  // namespace cumulus::service
