#include "core/request.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cumulus {
namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

std::string fmt(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

// Helpers that bind a field to a member through a reference-returning lambda. `field` fills
// what every kind shares; the kinds add their range, choices and JSON conversion.
template <class Ref>
FieldSpec field(std::string name, FieldKind kind, std::string description, Ref ref) {
  FieldSpec f;
  f.name = std::move(name);
  f.kind = kind;
  f.description = std::move(description);
  f.get = [ref](const RenderRequest& r) { return ojson(ref(const_cast<RenderRequest&>(r))); };
  return f;
}

template <class Ref>
FieldSpec num(std::string name, std::string description, double lo, double hi, Ref ref) {
  FieldSpec f = field(std::move(name), FieldKind::Number, std::move(description), ref);
  f.minimum = lo;
  f.maximum = hi;
  // + 0.0 turns -0 into +0, so that 0 and -0 give the same canonical request.
  f.set = [ref](RenderRequest& r, const json& v) { ref(r) = v.get<double>() + 0.0; };
  return f;
}

template <class Ref>
FieldSpec integer(std::string name, std::string description, double lo, double hi, Ref ref,
                  std::vector<int64_t> allowed = {}) {
  FieldSpec f = field(std::move(name), FieldKind::Integer, std::move(description), ref);
  f.minimum = lo;
  f.maximum = hi;
  f.allowedIntegers = std::move(allowed);
  f.set = [ref](RenderRequest& r, const json& v) { ref(r) = int(v.get<int64_t>()); };
  return f;
}

template <class Ref>
FieldSpec choice(std::string name, std::string description, std::vector<std::string> choices, Ref ref) {
  FieldSpec f = field(std::move(name), FieldKind::String, std::move(description), ref);
  f.choices = std::move(choices);
  f.set = [ref](RenderRequest& r, const json& v) { ref(r) = v.get<std::string>(); };
  return f;
}

template <class Ref>
FieldSpec boolean(std::string name, std::string description, Ref ref) {
  FieldSpec f = field(std::move(name), FieldKind::Boolean, std::move(description), ref);
  f.set = [ref](RenderRequest& r, const json& v) { ref(r) = v.get<bool>(); };
  return f;
}

// A fixed-size array of numbers bound to a glm::vec<N, double>.
template <int N, class Ref>
FieldSpec vecN(std::string name, std::string description, double lo, double hi, Ref ref) {
  FieldSpec f;
  f.name = std::move(name);
  f.kind = N == 2 ? FieldKind::Vec2 : FieldKind::Vec3;
  f.description = std::move(description);
  f.minimum = lo;
  f.maximum = hi;
  f.get = [ref](const RenderRequest& r) {
    const glm::vec<N, double>& v = ref(const_cast<RenderRequest&>(r));
    ojson a = ojson::array();
    for (int i = 0; i < N; ++i) a.push_back(v[i]);
    return a;
  };
  f.set = [ref](RenderRequest& r, const json& v) {
    glm::vec<N, double> out;
    for (int i = 0; i < N; ++i) out[i] = v[size_t(i)].get<double>() + 0.0;  // -0 -> +0, as for numbers
    ref(r) = out;
  };
  return f;
}

template <class Ref>
FieldSpec vec2(std::string name, std::string description, double lo, double hi, Ref ref) {
  return vecN<2>(std::move(name), std::move(description), lo, hi, ref);
}

template <class Ref>
FieldSpec vec3(std::string name, std::string description, double lo, double hi, Ref ref) {
  return vecN<3>(std::move(name), std::move(description), lo, hi, ref);
}

#define REF(member) [](RenderRequest& r) -> auto& { return r.member; }

std::vector<SectionSpec> buildSchema() {
  std::vector<SectionSpec> s;
  s.push_back({"camera", "Camera. World frame: Y up, north = -Z, east = +X, ground at y = 0 below the origin.",
               {
                   choice("kind",
                          "'perspective'; 'cubemap' (six 90-degree faces stacked +X,-X,+Y,-Y,+Z,-Z as OpenEXR's cube "
                          "map: output.width is the face size, the height 6 x width); 'equirect' (2:1 latitude-"
                          "longitude panorama, height = width / 2). Environment maps face heading_deg with their +Z "
                          "axis (+Y up, +X to the left) and ignore pitch_deg, roll_deg and vfov_deg.",
                          {"perspective", "cubemap", "equirect"}, REF(camera.kind)),
                   vec3("position_m", "Camera position in metres; y is the height above the ground at the origin.", -1e6,
                        1e6, REF(camera.position_m)),
                   num("heading_deg", "View direction, degrees clockwise from north.", -360.0, 360.0, REF(camera.heading_deg)),
                   num("pitch_deg", "Degrees above the horizon.", -90.0, 90.0, REF(camera.pitch_deg)),
                   num("roll_deg", "Bank to the right about the view direction, degrees.", -180.0, 180.0,
                       REF(camera.roll_deg)),
                   num("vfov_deg", "Vertical field of view, degrees.", 1.0, 170.0, REF(camera.vfov_deg)),
               }});
  s.push_back({"sun", "Direction towards the sun.",
               {
                   num("elevation_deg", "Degrees above the horizon (negative: below).", -90.0, 90.0, REF(sun.elevation_deg)),
                   num("azimuth_deg", "Degrees clockwise from north.", -360.0, 360.0, REF(sun.azimuth_deg)),
               }});
  s.push_back({"atmosphere", "Physical atmosphere (Earth's clear sky by default).",
               {
                   num("planet_radius_m", "Radius of the planet.", 1e5, 1e8, REF(atmosphere.planetRadius_m)),
                   num("atmosphere_height_m", "Height of the top of the atmosphere above the ground.", 1e4, 1e6,
                       REF(atmosphere.atmosphereHeight_m)),
                   num("rayleigh_scale_height_m", "Scale height of the air molecules' density.", 100.0, 1e5,
                       REF(atmosphere.rayleighScaleHeight_m)),
                   num("mie_scale_height_m", "Scale height of the aerosols' density.", 10.0, 1e5,
                       REF(atmosphere.mieScaleHeight_m)),
                   num("rayleigh_density_scale", "Multiplier of the air molecules' density.", 0.0, 10.0,
                       REF(atmosphere.rayleighDensityScale)),
                   num("mie_density_scale", "Multiplier of the aerosols' density (turbidity, haze).", 0.0, 50.0,
                       REF(atmosphere.mieDensityScale)),
                   num("ozone_density_scale", "Multiplier of the ozone density.", 0.0, 10.0,
                       REF(atmosphere.ozoneDensityScale)),
                   num("mie_g", "Asymmetry of aerosol scattering (Cornette-Shanks g).", 0.0, 0.999,
                       REF(atmosphere.miePhaseG)),
                   num("ground_albedo", "Lambertian albedo of the ground.", 0.0, 1.0, REF(atmosphere.groundAlbedo)),
                   num("sun_angular_radius_deg", "Angular radius of the solar disk.", 0.05, 5.0,
                       REF(atmosphere.sunAngularRadius_deg)),
                   num("solar_irradiance_scale", "Multiplier of the solar spectral irradiance.", 0.0, 1e3,
                       REF(atmosphere.solarIrradianceScale)),
               }});
  s.push_back({"clouds", "The cumulus layer (coverage 0: none).",
               {
                   num("coverage", "Fraction of the sky the clouds cover, 0..1 (0: no clouds).", 0.0, 1.0,
                       REF(clouds.coverage)),
                   num("density", "Multiplier of the particles' extinction.", 0.05, 20.0, REF(clouds.density)),
                   num("base_altitude_m", "Altitude of the flat cloud bases.", 500.0, 10000.0, REF(clouds.base_altitude_m)),
                   num("thickness_m", "Thickness of the cloud layer.", 100.0, 1500.0, REF(clouds.thickness_m)),
                   vec2("wind_mps", "Wind (east, north) in m/s; moves the clouds with time_s.", -100.0, 100.0,
                        REF(clouds.wind_mps)),
                   num("time_s", "Time in seconds (the clouds drift with the wind).", 0.0, 1e7, REF(clouds.time_s)),
                   integer("seed", "Seed of the cloud field (same seed, same clouds).", 0, 2147483647, REF(clouds.seed)),
                   choice("quality", "Particle grid preset.", {"draft", "normal", "high"}, REF(clouds.quality)),
                   choice("resolution",
                          "Resolution the particles are drawn at, then upsampled: 'full', 'half', 'quarter', or "
                          "'preset' (the quality preset's: draft quarter, normal half, high full).",
                          {"preset", "full", "half", "quarter"}, REF(clouds.resolution)),
                   choice("blending",
                          "How overlapping particles combine: 'volume' merges them as one medium (volume-aware "
                          "blending), 'alpha' blends each over the next (plain back-to-front, for comparison).",
                          {"volume", "alpha"}, REF(clouds.blending)),
                   boolean("light_shafts", "Light shafts: the air in the clouds' shadow scatters less sunlight.",
                           REF(clouds.light_shafts)),
                   choice("weather_map_png_base64",
                          "Optional coverage map: a base64 PNG whose first channel (0..1) replaces the large-scale "
                          "cloud field; row 0 at the north edge, centred on the origin, repeating.",
                          {}, REF(clouds.weather_map_png_base64)),
                   vec2("weather_map_extent_m", "World size (east-west, north-south) of the weather map in metres.",
                        100.0, 1e6, REF(clouds.weather_map_extent_m)),
               }});
  s.push_back({"output", "Image size and encoding.",
               {
                   integer("width", "Image width in pixels.", 1, 16384, REF(output.width)),
                   integer("height", "Image height in pixels.", 1, 16384, REF(output.height)),
                   choice("format", "Which files: linear OpenEXR, tone-mapped PNG, or both.", {"exr", "png", "both"},
                          REF(output.format)),
                   choice("exr_pixel", "EXR channel type.", {"float", "half"}, REF(output.exr_pixel)),
                   integer("png_bits", "PNG bits per channel (8 or 16).", 8, 16, REF(output.png_bits), {8, 16}),
                   num("exposure_ev", "PNG exposure: linear radiance is multiplied by 2^exposure_ev before the tone curve.",
                       -20.0, 20.0, REF(output.exposure_ev)),
                   choice("tone_curve", "PNG tone curve: filmic (ACES fit) or linear clamp.", {"filmic", "linear"},
                          REF(output.tone_curve)),
                   boolean("dither", "PNG: triangular dither of 1 LSB against banding (deterministic).", REF(output.dither)),
               }});
  return s;
}

std::string kindName(const FieldSpec& f) {
  switch (f.kind) {
    case FieldKind::Number: return "a number in [" + fmt(f.minimum) + ", " + fmt(f.maximum) + "]";
    case FieldKind::Integer: {
      if (f.allowedIntegers.empty()) return "an integer in [" + fmt(f.minimum) + ", " + fmt(f.maximum) + "]";
      std::string s = "one of";
      for (size_t i = 0; i < f.allowedIntegers.size(); ++i) s += (i ? ", " : " ") + std::to_string(f.allowedIntegers[i]);
      return s;
    }
    case FieldKind::Boolean: return "true or false";
    case FieldKind::Vec2: return "an array of 2 numbers in [" + fmt(f.minimum) + ", " + fmt(f.maximum) + "]";
    case FieldKind::Vec3: return "an array of 3 numbers in [" + fmt(f.minimum) + ", " + fmt(f.maximum) + "]";
    case FieldKind::String: {
      if (f.choices.empty()) return "a string of at most " + std::to_string(kMaxStringBytes) + " bytes";
      std::string s = "one of";
      for (size_t i = 0; i < f.choices.size(); ++i) s += (i ? ", \"" : " \"") + f.choices[i] + "\"";
      return s;
    }
  }
  return "?";
}

bool finiteInRange(const json& v, double lo, double hi) {
  if (!v.is_number()) return false;
  const double d = v.get<double>();
  return std::isfinite(d) && d >= lo && d <= hi;
}

// Returns the rule broken by value `v` of field `f`, or an empty string.
std::string check(const FieldSpec& f, const json& v) {
  const std::string rule = "must be " + kindName(f);
  switch (f.kind) {
    case FieldKind::Number:
      return finiteInRange(v, f.minimum, f.maximum) ? "" : rule;
    case FieldKind::Integer:
      if (!v.is_number_integer() && !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>())) return rule;
      if (!finiteInRange(v, f.minimum, f.maximum)) return rule;
      if (!f.allowedIntegers.empty() &&
          std::find(f.allowedIntegers.begin(), f.allowedIntegers.end(), int64_t(v.get<double>())) == f.allowedIntegers.end())
        return rule;
      return "";
    case FieldKind::Boolean:
      return v.is_boolean() ? "" : rule;
    case FieldKind::String:
      if (!v.is_string()) return rule;
      if (f.choices.empty()) return v.get_ref<const std::string&>().size() <= kMaxStringBytes ? "" : rule;
      for (const auto& c : f.choices)
        if (v.get<std::string>() == c) return "";
      return rule;
    case FieldKind::Vec2:
    case FieldKind::Vec3:
      if (!v.is_array() || v.size() != (f.kind == FieldKind::Vec2 ? 2u : 3u)) return rule;
      for (const auto& e : v)
        if (!finiteInRange(e, f.minimum, f.maximum)) return rule;
      return "";
  }
  return rule;
}

// An environment map's height follows from its width: set here when the request leaves it out,
// an error when it gives another.
void deriveEnvironmentSize(RenderRequest& r, bool heightGiven, std::vector<FieldError>& errors) {
  const std::string& kind = r.camera.kind;
  if (kind == "perspective") return;
  int height = 0;
  if (kind == "cubemap") {
    constexpr int kMaxFace = 16384 / 6;
    if (r.output.width > kMaxFace) {
      errors.push_back({"output.width", "must be at most " + std::to_string(kMaxFace) +
                                            " for a cube map (the face size; the image is 6 faces tall)"});
      return;
    }
    height = 6 * r.output.width;
  } else {
    if (r.output.width % 2 != 0 || r.output.width < 4) {
      errors.push_back({"output.width", "must be an even number >= 4 for an equirect panorama (height = width / 2)"});
      return;
    }
    height = r.output.width / 2;
  }
  if (heightGiven && r.output.height != height) {
    errors.push_back({"output.height", "must be " + std::to_string(height) + " for camera.kind \"" + kind + "\" (" +
                                           (kind == "cubemap" ? "6 x" : "1/2 x") +
                                           " output.width), or left out"});
    return;
  }
  r.output.height = height;
}

// Rules that involve more than one field.
void crossChecks(const RenderRequest& r, std::vector<FieldError>& errors) {
  const auto& a = r.atmosphere;
  const glm::dvec3 planet = r.camera.position_m + glm::dvec3(0.0, a.planetRadius_m, 0.0);
  const double altitude_m = glm::length(planet) - a.planetRadius_m;
  const double maxAltitude_m = 0.9 * a.atmosphereHeight_m;
  if (altitude_m < 0.1 || altitude_m > maxAltitude_m)
    errors.push_back({"camera.position_m", "must put the camera between 0.1 m above the ground and " + fmt(maxAltitude_m) +
                                               " m (0.9 x atmosphere_height_m); it is at " + fmt(altitude_m) + " m"});
}

}  // namespace
}  // namespace cumulus

#include "clouds/field.hpp"

namespace cumulus {
namespace {
void weatherMapCheck(const RenderRequest& r, std::vector<FieldError>& errors) {
  if (r.clouds.weather_map_png_base64.empty()) return;
  auto m = clouds::decodeWeatherMap(r.clouds.weather_map_png_base64, r.clouds.weather_map_extent_m);
  if (!m) errors.push_back({"clouds.weather_map_png_base64", m.error().message});
}
}  // namespace

const std::vector<SectionSpec>& requestSchema() {
  static const std::vector<SectionSpec> schema = buildSchema();
  return schema;
}

std::string ParseOutcome::describe() const {
  if (!syntaxError.empty()) return syntaxError;
  std::string out;
  for (const auto& e : errors) out += (out.empty() ? "" : "\n") + e.field + ": " + e.rule;
  return out;
}

ParseOutcome parseRequest(const std::string& text) {
  ParseOutcome out;
  json body;
  try {
    body = json::parse(text);
  } catch (const json::parse_error& e) {
    out.syntaxError = "malformed JSON at byte " + std::to_string(e.byte) + ": " + e.what();
    return out;
  } catch (const json::exception& e) {
    // e.g. out_of_range for 1e400, which overflows a double.
    out.syntaxError = std::string("malformed JSON: ") + e.what();
    return out;
  }
  return parseRequest(body);
}

ParseOutcome parseRequest(const char* text) { return parseRequest(std::string(text)); }

ParseOutcome parseRequest(const json& body) {
  ParseOutcome out;
  if (!body.is_object()) {
    out.errors.push_back({"(body)", "must be a JSON object"});
    return out;
  }
  const auto& schema = requestSchema();
  for (auto it = body.begin(); it != body.end(); ++it) {
    const SectionSpec* section = nullptr;
    for (const auto& s : schema)
      if (s.name == it.key()) section = &s;
    if (!section) {
      out.errors.push_back({it.key(), "is not a known field"});
      continue;
    }
    if (!it.value().is_object()) {
      out.errors.push_back({it.key(), "must be an object"});
      continue;
    }
    for (auto f = it.value().begin(); f != it.value().end(); ++f) {
      const FieldSpec* field = nullptr;
      for (const auto& fs : section->fields)
        if (fs.name == f.key()) field = &fs;
      const std::string path = section->name + "." + f.key();
      if (!field) {
        out.errors.push_back({path, "is not a known field"});
        continue;
      }
      if (std::string rule = check(*field, f.value()); !rule.empty()) {
        out.errors.push_back({path, rule});
        continue;
      }
      field->set(out.request, f.value());
    }
  }
  if (out.errors.empty()) {
    const bool heightGiven = body.contains("output") && body["output"].contains("height");
    deriveEnvironmentSize(out.request, heightGiven, out.errors);
    crossChecks(out.request, out.errors);
    weatherMapCheck(out.request, out.errors);
  }
  return out;
}

ojson canonicalJson(const RenderRequest& request) {
  ojson out = ojson::object();
  for (const auto& s : requestSchema()) {
    ojson section = ojson::object();
    for (const auto& f : s.fields) section[f.name] = f.get(request);
    out[s.name] = std::move(section);
  }
  return out;
}

ojson requestJsonSchema() {
  const RenderRequest defaults;
  ojson root = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
                {"title", "Cumulus render request"},
                {"type", "object"},
                {"additionalProperties", false}};
  ojson props = ojson::object();
  for (const auto& s : requestSchema()) {
    ojson sp = {{"type", "object"}, {"description", s.description}, {"additionalProperties", false}};
    ojson fp = ojson::object();
    for (const auto& f : s.fields) {
      ojson p = {{"description", f.description}, {"default", f.get(defaults)}};
      switch (f.kind) {
        case FieldKind::Number: p["type"] = "number"; p["minimum"] = f.minimum; p["maximum"] = f.maximum; break;
        case FieldKind::Integer:
          p["type"] = "integer";
          p["minimum"] = f.minimum;
          p["maximum"] = f.maximum;
          if (!f.allowedIntegers.empty()) p["enum"] = f.allowedIntegers;
          break;
        case FieldKind::Boolean: p["type"] = "boolean"; break;
        case FieldKind::String:
          p["type"] = "string";
          if (f.choices.empty()) p["maxLength"] = kMaxStringBytes;
          else p["enum"] = f.choices;
          break;
        case FieldKind::Vec2:
        case FieldKind::Vec3:
          p["type"] = "array";
          p["items"] = {{"type", "number"}, {"minimum", f.minimum}, {"maximum", f.maximum}};
          p["minItems"] = f.kind == FieldKind::Vec2 ? 2 : 3;
          p["maxItems"] = f.kind == FieldKind::Vec2 ? 2 : 3;
          break;
      }
      fp[f.name] = std::move(p);
    }
    sp["properties"] = std::move(fp);
    props[s.name] = std::move(sp);
  }
  root["properties"] = std::move(props);
  return root;
}

}  // namespace cumulus
