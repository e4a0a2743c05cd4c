#pragma once
// The render request: one JSON schema for the CLI and the HTTP service. Every field has a
// default (so "{}" is the default scene); unknown fields, wrong types and out-of-range values
// are errors naming the field and the rule. The schema is data (requestSchema()), from which the
// parser, the canonical form and the JSON Schema published by the service are all derived.
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "atmosphere/settings.hpp"

namespace cumulus {

struct CameraRequest {
  // "perspective"; "cubemap": six 90-degree faces in OpenEXR's cube layout (output.width = face
  // size, height 6 x width); "equirect": a 2:1 latitude-longitude panorama. The two environment
  // maps use position_m and heading_deg (the direction of their +Z axis) and ignore pitch, roll
  // and vfov; see core/environment.hpp for their frame.
  std::string kind = "perspective";
  glm::dvec3 position_m{0.0, 2.0, 0.0};  // world frame: Y up, north -Z, east +X
  double heading_deg = 0.0;              // clockwise from north
  double pitch_deg = 10.0;               // up from the horizon
  double roll_deg = 0.0;                 // banks right
  double vfov_deg = 60.0;                // vertical field of view
};

struct SunRequest {
  double elevation_deg = 30.0;
  double azimuth_deg = 30.0;  // clockwise from north
};

struct OutputRequest {
  int width = 1280;
  int height = 720;
  std::string format = "both";     // "exr", "png" or "both"
  std::string exr_pixel = "float";  // "float" or "half"
  int png_bits = 8;                 // 8 or 16
  double exposure_ev = 2.0;         // PNG only: linear values are scaled by 2^exposure_ev
  std::string tone_curve = "filmic";  // "filmic" or "linear"
  bool dither = true;
};

struct CloudsRequest {
  double coverage = 0.4;  // 0: no clouds
  double density = 1.0;
  double base_altitude_m = 1500.0;
  double thickness_m = 800.0;
  glm::dvec2 wind_mps{5.0, 0.0};  // (east, north)
  double time_s = 0.0;
  int seed = 1;
  std::string quality = "normal";
  std::string resolution = "preset";  // of the particles: "preset", "full", "half", "quarter"
  std::string blending = "volume";  // "volume" (volume-aware) or "alpha" (plain, for comparison)
  bool light_shafts = true;         // darken the air the clouds shade
  std::string weather_map_png_base64;  // empty: the procedural field
  glm::dvec2 weather_map_extent_m{20000.0, 20000.0};
};

struct RenderRequest {
  CameraRequest camera;
  SunRequest sun;
  atmosphere::AtmosphereSettings atmosphere;
  CloudsRequest clouds;
  OutputRequest output;
};

struct FieldError {
  std::string field;  // dotted path, e.g. "camera.vfov_deg"
  std::string rule;   // e.g. "must be a number in [1, 170]"
};

// Parses and validates a request; on failure `errors` lists every problem found.
struct ParseOutcome {
  RenderRequest request;
  std::vector<FieldError> errors;
  std::string syntaxError;  // set when the text is not JSON (with the byte position)
  bool ok() const { return errors.empty() && syntaxError.empty(); }
  std::string describe() const;  // all errors, one per line
};
ParseOutcome parseRequest(const std::string& text);
ParseOutcome parseRequest(const char* text);  // a literal converts equally well to string and json
ParseOutcome parseRequest(const nlohmann::json& body);

// Every field with its value, keys in schema order: the same request always gives the same
// text, whatever the order or spelling of defaults in the input.
nlohmann::ordered_json canonicalJson(const RenderRequest& request);

// ---- the schema
enum class FieldKind { Number, Integer, Boolean, String, Vec2, Vec3 };

struct FieldSpec {
  std::string name;
  FieldKind kind;
  std::string description;
  double minimum = 0.0, maximum = 0.0;  // inclusive; Number, Integer, Vec3 (per component)
  std::vector<std::string> choices;     // String: allowed values (empty: any string up to kMaxStringBytes)
  std::vector<int64_t> allowedIntegers; // Integer: allowed values (empty: the whole range)
  std::function<nlohmann::ordered_json(const RenderRequest&)> get;
  std::function<void(RenderRequest&, const nlohmann::json&)> set;  // value already validated
};

struct SectionSpec {
  std::string name;
  std::string description;
  std::vector<FieldSpec> fields;
};

const std::vector<SectionSpec>& requestSchema();
inline constexpr size_t kMaxStringBytes = 24u << 20;  // a base64 weather map of up to ~18 MB

// JSON Schema (2020-12 dialect, as OpenAPI 3.1 uses) of the request body.
nlohmann::ordered_json requestJsonSchema();

}  // namespace cumulus
