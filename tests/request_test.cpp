// Unit tests of the render request: parsing, validation, the canonical form and the published
// JSON Schema. Every test runs without a GPU.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "core/request.hpp"
#include "core/work.hpp"

using namespace cumulus;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

// All errors as "field: rule" lines, for failure messages.
std::string describeAll(const ParseOutcome& o) { return o.describe().empty() ? "(no errors)" : o.describe(); }

// The fields named by the errors of `o`.
std::vector<std::string> errorFields(const ParseOutcome& o) {
  std::vector<std::string> f;
  for (const auto& e : o.errors) f.push_back(e.field);
  return f;
}

// parseRequest of JSON text. (A string literal cannot be passed to parseRequest directly: it
// converts equally well to std::string and to nlohmann::json, so the call is ambiguous.)
ParseOutcome parseText(const std::string& text) { return parseRequest(text); }

// Expects that parsing `body` fails with exactly one error, on `field`, with a non-empty rule.
void expectOnlyErrorOn(const ParseOutcome& o, const std::string& field) {
  EXPECT_FALSE(o.ok());
  EXPECT_TRUE(o.syntaxError.empty()) << o.syntaxError;
  ASSERT_EQ(o.errors.size(), 1u) << describeAll(o);
  EXPECT_EQ(o.errors[0].field, field) << describeAll(o);
  EXPECT_FALSE(o.errors[0].rule.empty());
}

// {section: {field: value}}
json single(const std::string& section, const std::string& field, const json& value) {
  json body = json::object();
  body[section][field] = value;
  return body;
}

std::string canonicalText(const RenderRequest& r) { return canonicalJson(r).dump(); }

const FieldSpec* findField(const std::string& section, const std::string& field) {
  for (const auto& s : requestSchema())
    if (s.name == section)
      for (const auto& f : s.fields)
        if (f.name == field) return &f;
  return nullptr;
}

// ------------------------------------------------------------------------------ defaults

TEST(ParseRequest, EmptyObjectIsTheDefaultScene) {
  const ParseOutcome o = parseText("{}");
  ASSERT_TRUE(o.ok()) << describeAll(o);
  const RenderRequest& r = o.request;
  EXPECT_EQ(r.camera.position_m, glm::dvec3(0.0, 2.0, 0.0));
  EXPECT_EQ(r.camera.vfov_deg, 60.0);
  EXPECT_EQ(r.camera.heading_deg, 0.0);
  EXPECT_EQ(r.camera.pitch_deg, 10.0);
  EXPECT_EQ(r.camera.roll_deg, 0.0);
  EXPECT_EQ(r.sun.elevation_deg, 30.0);
  EXPECT_EQ(r.clouds.coverage, 0.4) << "the default scene is a cumulus sky";
  EXPECT_EQ(r.output.exposure_ev, 2.0);
  EXPECT_EQ(r.output.width, 1280);
  EXPECT_EQ(r.output.height, 720);
  EXPECT_EQ(r.output.format, "both");
  EXPECT_EQ(canonicalText(r), canonicalText(RenderRequest{}));
}

TEST(ParseRequest, EmptySectionsAreAllowed) {
  const ParseOutcome o = parseText(R"({"camera":{},"sun":{},"atmosphere":{},"output":{}})");
  ASSERT_TRUE(o.ok()) << describeAll(o);
  EXPECT_EQ(canonicalText(o.request), canonicalText(RenderRequest{}));
}

TEST(ParseRequest, TextAndJsonOverloadsAgree) {
  const std::string text = R"({"camera":{"vfov_deg":45},"output":{"width":64,"format":"png"}})";
  const ParseOutcome a = parseRequest(text);
  const ParseOutcome b = parseRequest(json::parse(text));
  ASSERT_TRUE(a.ok()) << describeAll(a);
  ASSERT_TRUE(b.ok()) << describeAll(b);
  EXPECT_EQ(canonicalText(a.request), canonicalText(b.request));
}

TEST(ParseRequest, ValuesReachTheirStructMembers) {
  // Spot checks that the schema binds each name to the member it documents.
  const ParseOutcome o = parseText(R"({
    "camera": {"position_m": [10, 20, -30], "heading_deg": 90, "pitch_deg": 5, "roll_deg": -3, "vfov_deg": 45},
    "sun": {"elevation_deg": -4, "azimuth_deg": 120},
    "atmosphere": {"planet_radius_m": 6.4e6, "atmosphere_height_m": 80000, "mie_g": 0.7, "ground_albedo": 0.1,
                   "sun_angular_radius_deg": 0.5},
    "output": {"width": 320, "height": 200, "format": "exr", "exr_pixel": "half", "png_bits": 16,
               "exposure_ev": -1.5, "tone_curve": "linear", "dither": false}})");
  ASSERT_TRUE(o.ok()) << describeAll(o);
  const RenderRequest& r = o.request;
  EXPECT_EQ(r.camera.position_m, glm::dvec3(10.0, 20.0, -30.0));
  EXPECT_EQ(r.camera.heading_deg, 90.0);
  EXPECT_EQ(r.camera.pitch_deg, 5.0);
  EXPECT_EQ(r.camera.roll_deg, -3.0);
  EXPECT_EQ(r.camera.vfov_deg, 45.0);
  EXPECT_EQ(r.sun.elevation_deg, -4.0);
  EXPECT_EQ(r.sun.azimuth_deg, 120.0);
  EXPECT_EQ(r.atmosphere.planetRadius_m, 6.4e6);
  EXPECT_EQ(r.atmosphere.atmosphereHeight_m, 80000.0);
  EXPECT_EQ(r.atmosphere.miePhaseG, 0.7);
  EXPECT_EQ(r.atmosphere.groundAlbedo, 0.1);
  EXPECT_EQ(r.atmosphere.sunAngularRadius_deg, 0.5);
  EXPECT_EQ(r.output.width, 320);
  EXPECT_EQ(r.output.height, 200);
  EXPECT_EQ(r.output.format, "exr");
  EXPECT_EQ(r.output.exr_pixel, "half");
  EXPECT_EQ(r.output.png_bits, 16);
  EXPECT_EQ(r.output.exposure_ev, -1.5);
  EXPECT_EQ(r.output.tone_curve, "linear");
  EXPECT_FALSE(r.output.dither);
}

// -------------------------------------------------------------------------------- errors

TEST(ParseRequest, UnknownTopLevelKeyIsNamed) {
  expectOnlyErrorOn(parseText(R"({"weather":{}})"), "weather");
}

TEST(ParseRequest, UnknownNestedKeyIsNamedWithDottedPath) {
  expectOnlyErrorOn(parseText(R"({"camera":{"fov":60}})"), "camera.fov");
  // Names are case-sensitive: a near miss is still unknown, not silently ignored.
  expectOnlyErrorOn(parseText(R"({"output":{"Width":64}})"), "output.Width");
}

TEST(ParseRequest, WrongTypeIsNamed) {
  expectOnlyErrorOn(parseText(R"({"camera":{"vfov_deg":"60"}})"), "camera.vfov_deg");
  expectOnlyErrorOn(parseText(R"({"camera":{"vfov_deg":true}})"), "camera.vfov_deg");
  expectOnlyErrorOn(parseText(R"({"camera":{"vfov_deg":null}})"), "camera.vfov_deg");
  expectOnlyErrorOn(parseText(R"({"output":{"width":"64"}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"dither":1}})"), "output.dither");
  expectOnlyErrorOn(parseText(R"({"output":{"dither":"true"}})"), "output.dither");
  expectOnlyErrorOn(parseText(R"({"output":{"format":1}})"), "output.format");
}

TEST(ParseRequest, OutOfRangeIsNamedWithTheRule) {
  const ParseOutcome o = parseText(R"({"camera":{"vfov_deg":0}})");
  expectOnlyErrorOn(o, "camera.vfov_deg");
  if (!o.errors.empty()) {
    EXPECT_EQ(o.errors[0].rule, "must be a number in [1, 170]");
  }
  expectOnlyErrorOn(parseText(R"({"output":{"width":0}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"width":-1}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"width":20000}})"), "output.width");
}

TEST(ParseRequest, IntegerFieldsRejectFractions) {
  const ParseOutcome o = parseText(R"({"output":{"width":10.5}})");
  expectOnlyErrorOn(o, "output.width");
  if (!o.errors.empty()) {
    EXPECT_NE(o.errors[0].rule.find("integer"), std::string::npos) << o.errors[0].rule;
  }
}

TEST(ParseRequest, IntegerFieldsAcceptIntegralFloats) {
  // JSON Schema counts 64.0 as an integer, so the parser does too; the canonical form is 64.
  const ParseOutcome o = parseText(R"({"output":{"width":64.0,"height":36}})");
  ASSERT_TRUE(o.ok()) << describeAll(o);
  EXPECT_EQ(o.request.output.width, 64);
  EXPECT_EQ(canonicalJson(o.request)["output"]["width"].dump(), "64");
}

TEST(ParseRequest, HugeIntegersAreRejectedNotTruncated) {
  // 2^32 + 64 would become 64 if narrowed to int before the range check.
  expectOnlyErrorOn(parseText(R"({"output":{"width":4294967360}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"width":18446744073709551615}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"width":-9223372036854775808}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"output":{"width":1e20}})"), "output.width");
}

TEST(ParseRequest, OverflowingNumbersAreRejectedWithoutThrowing) {
  // 1e400 is valid JSON grammar but overflows a double. Whatever parseRequest makes of it (a
  // syntax error, or infinity failing the range check), it must return an error: an escaping
  // exception terminates the CLI and fails a service request with no message naming the field.
  for (const std::string text : {R"({"camera":{"vfov_deg":1e400}})", R"({"camera":{"vfov_deg":-1e400}})",
                                 R"({"output":{"width":1e400}})", R"({"camera":{"position_m":[0,1e400,0]}})"}) {
    SCOPED_TRACE(text);
    try {
      const ParseOutcome o = parseText(text);
      EXPECT_FALSE(o.ok());
      EXPECT_FALSE(o.describe().empty());
      if (o.syntaxError.empty()) {
        EXPECT_EQ(o.errors.size(), 1u) << describeAll(o);
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << "parseRequest threw instead of returning an error: " << e.what();
    }
  }
}

TEST(ParseRequest, NonFiniteValuesBuiltInMemoryAreRejected) {
  // JSON text cannot spell NaN, but the json overload can be handed one (the service builds
  // bodies in memory).
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expectOnlyErrorOn(parseRequest(single("camera", "vfov_deg", nan)), "camera.vfov_deg");
  expectOnlyErrorOn(parseRequest(single("camera", "vfov_deg", inf)), "camera.vfov_deg");
  expectOnlyErrorOn(parseRequest(single("output", "width", nan)), "output.width");
  expectOnlyErrorOn(parseRequest(single("output", "width", inf)), "output.width");
  expectOnlyErrorOn(parseRequest(single("camera", "position_m", json::array({0.0, nan, 0.0}))), "camera.position_m");
}

TEST(ParseRequest, BadEnumIsNamedWithTheChoices) {
  const ParseOutcome o = parseText(R"({"output":{"format":"jpg"}})");
  expectOnlyErrorOn(o, "output.format");
  if (!o.errors.empty()) {
    for (const char* c : {"exr", "png", "both"}) EXPECT_NE(o.errors[0].rule.find(c), std::string::npos) << o.errors[0].rule;
  }
  // Matching is exact.
  expectOnlyErrorOn(parseText(R"({"output":{"format":"EXR"}})"), "output.format");
  expectOnlyErrorOn(parseText(R"({"output":{"format":""}})"), "output.format");
}

TEST(ParseRequest, Vec3MustBeThreeNumbers) {
  for (const std::string v : {"[0, 2]", "[0, 2, 0, 1]", "[]", "2", "\"0,2,0\"", "[0, \"2\", 0]", "[0, null, 0]",
                              "{\"x\":0,\"y\":2,\"z\":0}", "[0, 1000001, 0]", "[-1000001, 2, 0]"}) {
    SCOPED_TRACE(v);
    expectOnlyErrorOn(parseText(R"({"camera":{"position_m":)" + v + "}}"), "camera.position_m");
  }
}

TEST(ParseRequest, SeveralErrorsAreAllReported) {
  const ParseOutcome o = parseText(R"({
    "camera": {"vfov_deg": 0, "bogus": 1},
    "output": {"format": "jpg", "width": 10.5},
    "nope": {},
    "sun": 3})");
  EXPECT_FALSE(o.ok());
  const std::vector<std::string> fields = errorFields(o);
  const std::set<std::string> got(fields.begin(), fields.end());
  const std::set<std::string> want = {"camera.vfov_deg", "camera.bogus", "output.format", "output.width", "nope", "sun"};
  EXPECT_EQ(got, want) << describeAll(o);
  EXPECT_EQ(o.errors.size(), want.size()) << describeAll(o);
  // describe() gives one line per error, each naming its field.
  const std::string d = o.describe();
  EXPECT_EQ(size_t(std::count(d.begin(), d.end(), '\n')), o.errors.size() - 1) << d;
  for (const auto& f : want) EXPECT_NE(d.find(f + ": "), std::string::npos) << d;
}

TEST(ParseRequest, SectionThatIsNotAnObjectIsNamed) {
  for (const std::string v : {"3", "[]", "null", "\"camera\"", "true"}) {
    SCOPED_TRACE(v);
    expectOnlyErrorOn(parseText(R"({"camera":)" + v + "}"), "camera");
  }
}

TEST(ParseRequest, BodyThatIsNotAnObjectIsRejected) {
  for (const std::string text : {"[]", "[{}]", "42", "null", "\"{}\"", "true"}) {
    SCOPED_TRACE(text);
    const ParseOutcome o = parseRequest(text);
    EXPECT_FALSE(o.ok());
    EXPECT_TRUE(o.syntaxError.empty()) << "valid JSON is not a syntax error: " << o.syntaxError;
    ASSERT_EQ(o.errors.size(), 1u) << describeAll(o);
    EXPECT_EQ(o.errors[0].field, "(body)");
  }
}

TEST(ParseRequest, MalformedJsonReportsTheBytePosition) {
  for (const std::string text : {"", "{", R"({"camera": })", R"({"camera": {"vfov_deg": 60,}})", "{} trailing",
                                 R"({"a" 1})", "{'camera': {}}"}) {
    SCOPED_TRACE(text);
    const ParseOutcome o = parseRequest(text);
    EXPECT_FALSE(o.ok());
    EXPECT_TRUE(o.errors.empty());
    std::smatch m;
    ASSERT_TRUE(std::regex_search(o.syntaxError, m, std::regex("byte ([0-9]+)"))) << o.syntaxError;
    const long byte = std::stol(m[1]);
    EXPECT_GE(byte, 1);
    EXPECT_LE(byte, long(text.size()) + 1);
    EXPECT_EQ(o.describe(), o.syntaxError);
  }
  // The position points at the problem, not at the start.
  const ParseOutcome late = parseText(R"({"camera": {"vfov_deg": 60}} x)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(late.syntaxError, m, std::regex("byte ([0-9]+)"))) << late.syntaxError;
  EXPECT_GE(std::stol(m[1]), 29);
}

TEST(ParseRequest, CameraBelowGroundIsRejected) {
  expectOnlyErrorOn(parseText(R"({"camera":{"position_m":[0,-5,0]}})"), "camera.position_m");
  expectOnlyErrorOn(parseText(R"({"camera":{"position_m":[0,0,0]}})"), "camera.position_m");
}

TEST(ParseRequest, CameraAboveNinetyPercentOfTheAtmosphereIsRejected) {
  // Default atmosphere: 100 km, so the ceiling is 90 km.
  expectOnlyErrorOn(parseText(R"({"camera":{"position_m":[0,95000,0]}})"), "camera.position_m");
  EXPECT_TRUE(parseText(R"({"camera":{"position_m":[0,89000,0]}})").ok());
  // The ceiling follows the request's own atmosphere, not the default one.
  expectOnlyErrorOn(parseText(R"({"atmosphere":{"atmosphere_height_m":10000},"camera":{"position_m":[0,9500,0]}})"),
                    "camera.position_m");
  EXPECT_TRUE(parseText(R"({"atmosphere":{"atmosphere_height_m":10000},"camera":{"position_m":[0,8500,0]}})").ok());
}

TEST(ParseRequest, CameraAltitudeIsMeasuredOnTheSphere) {
  // 1000 km east at y = 2 is ~78 km above the curved ground: still inside 90 km.
  EXPECT_TRUE(parseText(R"({"camera":{"position_m":[1000000,2,0]}})").ok());
  // On a small planet the same offset is far above the atmosphere.
  expectOnlyErrorOn(parseText(R"({"atmosphere":{"planet_radius_m":1e6},"camera":{"position_m":[1000000,2,0]}})"),
                    "camera.position_m");
}

TEST(ParseRequest, PngBitsMustBeEightOrSixteen) {
  EXPECT_TRUE(parseText(R"({"output":{"png_bits":8}})").ok());
  EXPECT_TRUE(parseText(R"({"output":{"png_bits":16}})").ok());
  expectOnlyErrorOn(parseText(R"({"output":{"png_bits":12}})"), "output.png_bits");
  expectOnlyErrorOn(parseText(R"({"output":{"png_bits":4}})"), "output.png_bits");
}

// ------------------------------------------------------------------------- canonical form

TEST(CanonicalJson, OrderAndExplicitDefaultsDoNotMatter) {
  // Keys out of schema order, defaults spelled out (some as integers), one real change.
  const ParseOutcome noisy = parseText(R"({
    "output": {"dither": true, "height": 720, "format": "both", "width": 64},
    "sun": {"azimuth_deg": 30, "elevation_deg": 30.0},
    "camera": {"vfov_deg": 60, "position_m": [0, 2.0, 0], "roll_deg": 0.0}})");
  const ParseOutcome minimal = parseText(R"({"output":{"width":64}})");
  ASSERT_TRUE(noisy.ok()) << describeAll(noisy);
  ASSERT_TRUE(minimal.ok()) << describeAll(minimal);
  RenderRequest expected;
  expected.output.width = 64;
  EXPECT_EQ(canonicalText(noisy.request), canonicalText(expected));
  EXPECT_EQ(canonicalText(minimal.request), canonicalText(expected));
  EXPECT_NE(canonicalText(expected), canonicalText(RenderRequest{}));
}

TEST(CanonicalJson, NegativeZeroIsTheSameRequestAsZero) {
  // -0.0 and 0 are the same angle and render the same image, so they must give the same
  // canonical text (it feeds cache keys and ETags).
  const ParseOutcome neg = parseText(R"({"camera":{"roll_deg":-0.0,"heading_deg":-0.0,"position_m":[-0.0,2,-0.0]}})");
  ASSERT_TRUE(neg.ok()) << describeAll(neg);
  EXPECT_EQ(canonicalText(neg.request), canonicalText(RenderRequest{}));
}

TEST(CanonicalJson, KeysFollowSchemaOrderAndCoverEveryField) {
  const ojson c = canonicalJson(RenderRequest{});
  const auto& schema = requestSchema();
  ASSERT_EQ(c.size(), schema.size());
  size_t si = 0;
  for (auto s = c.begin(); s != c.end(); ++s, ++si) {
    EXPECT_EQ(s.key(), schema[si].name);
    ASSERT_EQ(s.value().size(), schema[si].fields.size()) << s.key();
    size_t fi = 0;
    for (auto f = s.value().begin(); f != s.value().end(); ++f, ++fi) EXPECT_EQ(f.key(), schema[si].fields[fi].name);
  }
}

TEST(CanonicalJson, IsAFixedPointOfParse) {
  // Awkward doubles (not exactly representable, tiny, many digits) must survive dump -> parse.
  const std::vector<std::string> requests = {
      "{}",
      R"({"camera":{"position_m":[0.1,1234.5678901234567,-1e-7],"heading_deg":-359.99999999,"pitch_deg":0.3333333333333333,
          "vfov_deg":1},"sun":{"elevation_deg":-0.1,"azimuth_deg":359.9},
          "atmosphere":{"mie_g":0.999,"ground_albedo":1e-300,"planet_radius_m":6371008.8},
          "output":{"width":1,"height":16384,"format":"png","exr_pixel":"half","png_bits":16,"exposure_ev":-20,
                    "tone_curve":"linear","dither":false}})"};
  for (const auto& text : requests) {
    SCOPED_TRACE(text);
    const ParseOutcome first = parseRequest(text);
    ASSERT_TRUE(first.ok()) << describeAll(first);
    const std::string once = canonicalText(first.request);
    const ParseOutcome second = parseRequest(once);
    ASSERT_TRUE(second.ok()) << describeAll(second);
    EXPECT_EQ(canonicalText(second.request), once);
  }
}

// ----------------------------------------------------------------------------- JSON Schema

const char* jsonType(FieldKind k) {
  switch (k) {
    case FieldKind::Number: return "number";
    case FieldKind::Integer: return "integer";
    case FieldKind::Boolean: return "boolean";
    case FieldKind::String: return "string";
    case FieldKind::Vec2: return "array";
    case FieldKind::Vec3: return "array";
  }
  return "?";
}

TEST(RequestJsonSchema, DescribesEverySchemaFieldWithTypeRangeAndDefault) {
  const ojson js = requestJsonSchema();
  const ojson defaults = canonicalJson(RenderRequest{});
  EXPECT_EQ(js.value("$schema", ""), "https://json-schema.org/draft/2020-12/schema");
  EXPECT_EQ(js["type"], "object");
  EXPECT_EQ(js["additionalProperties"], false);
  ASSERT_TRUE(js.contains("properties"));
  EXPECT_EQ(js["properties"].size(), requestSchema().size());
  for (const auto& s : requestSchema()) {
    SCOPED_TRACE(s.name);
    ASSERT_TRUE(js["properties"].contains(s.name));
    const ojson& sec = js["properties"][s.name];
    EXPECT_EQ(sec["type"], "object");
    EXPECT_EQ(sec["additionalProperties"], false);
    EXPECT_FALSE(sec.value("description", "").empty());
    ASSERT_TRUE(sec.contains("properties"));
    EXPECT_EQ(sec["properties"].size(), s.fields.size());
    for (const auto& f : s.fields) {
      SCOPED_TRACE(f.name);
      ASSERT_TRUE(sec["properties"].contains(f.name));
      const ojson& p = sec["properties"][f.name];
      EXPECT_EQ(p["type"], jsonType(f.kind));
      EXPECT_FALSE(p.value("description", "").empty());
      ASSERT_TRUE(p.contains("default"));
      EXPECT_EQ(p["default"], defaults[s.name][f.name]);
      switch (f.kind) {
        case FieldKind::Number:
        case FieldKind::Integer:
          EXPECT_EQ(p["minimum"].get<double>(), f.minimum);
          EXPECT_EQ(p["maximum"].get<double>(), f.maximum);
          // The default itself is valid under the published range.
          EXPECT_GE(p["default"].get<double>(), f.minimum);
          EXPECT_LE(p["default"].get<double>(), f.maximum);
          break;
        case FieldKind::String:
          if (f.choices.empty()) {  // free text (the weather map)
            EXPECT_EQ(p["maxLength"].get<size_t>(), kMaxStringBytes);
            break;
          }
          EXPECT_EQ(p["enum"].get<std::vector<std::string>>(), f.choices);
          EXPECT_NE(std::find(f.choices.begin(), f.choices.end(), p["default"].get<std::string>()), f.choices.end());
          break;
        case FieldKind::Vec2:
          EXPECT_EQ(p["minItems"], 2);
          EXPECT_EQ(p["maxItems"], 2);
          EXPECT_EQ(p["items"]["type"], "number");
          break;
        case FieldKind::Vec3:
          EXPECT_EQ(p["minItems"], 3);
          EXPECT_EQ(p["maxItems"], 3);
          EXPECT_EQ(p["items"]["type"], "number");
          EXPECT_EQ(p["items"]["minimum"].get<double>(), f.minimum);
          EXPECT_EQ(p["items"]["maximum"].get<double>(), f.maximum);
          break;
        case FieldKind::Boolean:
          EXPECT_TRUE(p["default"].is_boolean());
          break;
      }
    }
  }
}

TEST(RequestJsonSchema, IsValidJsonText) {
  // The service publishes the dump; it must parse back to the same document.
  const ojson js = requestJsonSchema();
  EXPECT_EQ(ojson::parse(js.dump()), js);
}

// -------------------------------------------------------------- data-driven range checks

struct NumericCase {
  std::string section;
  const FieldSpec* field;
  std::string path() const { return section + "." + field->name; }
};

std::vector<NumericCase> numericFields() {
  std::vector<NumericCase> cases;
  for (const auto& s : requestSchema())
    for (const auto& f : s.fields)
      if (f.kind == FieldKind::Number || f.kind == FieldKind::Integer) cases.push_back({s.name, &f});
  return cases;
}

TEST(RequestRanges, SchemaHasNumericFields) {
  // Guards the data-driven tests below against passing vacuously.
  EXPECT_GE(numericFields().size(), 15u);
  EXPECT_NE(findField("camera", "vfov_deg"), nullptr);
  EXPECT_NE(findField("output", "width"), nullptr);
}

TEST(RequestRanges, MinimumAndMaximumAreAccepted) {
  // Defaults elsewhere keep the cross-checks quiet: the camera at 2 m is inside even the
  // smallest atmosphere (10 km -> 9 km ceiling) and png_bits' bounds are 8 and 16.
  for (const auto& c : numericFields()) {
    for (double v : {c.field->minimum, c.field->maximum}) {
      SCOPED_TRACE(c.path() + " = " + std::to_string(v));
      const json value = c.field->kind == FieldKind::Integer ? json(int64_t(v)) : json(v);
      const ParseOutcome o = parseRequest(single(c.section, c.field->name, value));
      ASSERT_TRUE(o.ok()) << describeAll(o);
      // The value landed in this field (and the canonical form reports it).
      EXPECT_EQ(canonicalJson(o.request)[c.section][c.field->name].get<double>(), v);
    }
  }
}

TEST(RequestRanges, JustOutsideTheRangeIsRejectedNamingTheField) {
  for (const auto& c : numericFields()) {
    const bool isInt = c.field->kind == FieldKind::Integer;
    const json below = isInt ? json(int64_t(c.field->minimum) - 1)
                             : json(std::nextafter(c.field->minimum, -std::numeric_limits<double>::infinity()));
    const json above = isInt ? json(int64_t(c.field->maximum) + 1)
                             : json(std::nextafter(c.field->maximum, std::numeric_limits<double>::infinity()));
    for (const json& v : {below, above}) {
      SCOPED_TRACE(c.path() + " = " + v.dump());
      expectOnlyErrorOn(parseRequest(single(c.section, c.field->name, v)), c.path());
    }
  }
}

TEST(RequestRanges, EachFieldChangesOnlyItself) {
  // Setting one field to a non-default value changes exactly that entry of the canonical form:
  // catches two names bound to one member, or a setter writing the wrong member.
  const ojson defaults = canonicalJson(RenderRequest{});
  for (const auto& c : numericFields()) {
    const double dflt = defaults[c.section][c.field->name].get<double>();
    const double v = dflt == c.field->maximum ? c.field->minimum : c.field->maximum;
    SCOPED_TRACE(c.path());
    const json value = c.field->kind == FieldKind::Integer ? json(int64_t(v)) : json(v);
    const ParseOutcome o = parseRequest(single(c.section, c.field->name, value));
    ASSERT_TRUE(o.ok()) << describeAll(o);
    const ojson got = canonicalJson(o.request);
    for (auto s = got.begin(); s != got.end(); ++s)
      for (auto f = s.value().begin(); f != s.value().end(); ++f) {
        const bool isThis = s.key() == c.section && f.key() == c.field->name;
        if (isThis)
          EXPECT_NE(f.value(), defaults[s.key()][f.key()]) << s.key() << "." << f.key();
        else
          EXPECT_EQ(f.value(), defaults[s.key()][f.key()]) << s.key() << "." << f.key() << " changed";
      }
  }
}

TEST(RequestRanges, EveryIntegerThePublishedSchemaAllowsIsAccepted) {
  // A client validating against requestJsonSchema() must not be refused by the parser for a
  // single-field value the schema allows (cross-field rules like the camera altitude aside).
  const ojson js = requestJsonSchema();
  for (const auto& c : numericFields()) {
    if (c.field->kind != FieldKind::Integer) continue;
    const ojson& p = js["properties"][c.section]["properties"][c.field->name];
    const int64_t lo = int64_t(p["minimum"].get<double>());
    const int64_t hi = int64_t(p["maximum"].get<double>());
    // Both ends, the middle and a couple of neighbours: enough to catch hidden extra rules.
    for (int64_t v : {lo, lo + 1, (lo + hi) / 2, hi - 1, hi}) {
      if (p.contains("enum") &&
          std::find(p["enum"].begin(), p["enum"].end(), ojson(v)) == p["enum"].end())
        continue;  // the schema itself excludes it
      SCOPED_TRACE(c.path() + " = " + std::to_string(v));
      const ParseOutcome o = parseRequest(single(c.section, c.field->name, v));
      EXPECT_TRUE(o.ok()) << "allowed by the published JSON Schema but rejected: " << describeAll(o);
    }
  }
}

TEST(RequestRanges, ChoiceAndBooleanFieldsAcceptExactlyTheirValues) {
  for (const auto& s : requestSchema())
    for (const auto& f : s.fields) {
      const std::string path = s.name + "." + f.name;
      SCOPED_TRACE(path);
      if (f.kind == FieldKind::String) {
        if (f.choices.empty()) {  // free text: any string, but not another type
          expectOnlyErrorOn(parseRequest(single(s.name, f.name, 5)), path);
          continue;
        }
        for (const auto& choice : f.choices) {
          const ParseOutcome o = parseRequest(single(s.name, f.name, choice));
          ASSERT_TRUE(o.ok()) << describeAll(o);
          EXPECT_EQ(canonicalJson(o.request)[s.name][f.name], choice);
        }
        expectOnlyErrorOn(parseRequest(single(s.name, f.name, f.choices[0] + "x")), path);
        expectOnlyErrorOn(parseRequest(single(s.name, f.name, json::array({f.choices[0]}))), path);
      } else if (f.kind == FieldKind::Boolean) {
        for (bool b : {true, false}) {
          const ParseOutcome o = parseRequest(single(s.name, f.name, b));
          ASSERT_TRUE(o.ok()) << describeAll(o);
          EXPECT_EQ(canonicalJson(o.request)[s.name][f.name], b);
        }
        expectOnlyErrorOn(parseRequest(single(s.name, f.name, 0)), path);
      }
    }
}

TEST(RequestRanges, Vec3FieldsCheckTypeAndLength) {
  // Only type and length here: component values are entangled with the camera altitude rule.
  for (const auto& s : requestSchema())
    for (const auto& f : s.fields) {
      if (f.kind != FieldKind::Vec3) continue;
      const std::string path = s.name + "." + f.name;
      SCOPED_TRACE(path);
      expectOnlyErrorOn(parseRequest(single(s.name, f.name, json::array({1.0, 2.0}))), path);
      expectOnlyErrorOn(parseRequest(single(s.name, f.name, json::array({1.0, 2.0, 3.0, 4.0}))), path);
      expectOnlyErrorOn(parseRequest(single(s.name, f.name, 1.0)), path);
      expectOnlyErrorOn(parseRequest(single(s.name, f.name, json::array({1.0, "2", 3.0}))), path);
    }
}

}  // namespace

// ------------------------------------------------------------------ environment maps, work kinds

namespace cumulus {
namespace {

TEST(ParseRequest, EnvironmentMapsDeriveTheirHeight) {
  const ParseOutcome cube = parseText(R"({"camera":{"kind":"cubemap"},"output":{"width":64}})");
  ASSERT_TRUE(cube.ok()) << describeAll(cube);
  EXPECT_EQ(cube.request.output.height, 384);
  const ParseOutcome pano = parseText(R"({"camera":{"kind":"equirect"},"output":{"width":512,"height":256}})");
  ASSERT_TRUE(pano.ok()) << describeAll(pano);
  EXPECT_EQ(pano.request.output.height, 256);
  EXPECT_EQ(parseText("{}").request.camera.kind, "perspective");
  // The canonical form spells the derived height out, so it parses back to the same request.
  const ParseOutcome again = parseRequest(json::parse(canonicalText(cube.request)));
  ASSERT_TRUE(again.ok()) << describeAll(again);
  EXPECT_EQ(canonicalText(again.request), canonicalText(cube.request));
}

TEST(ParseRequest, EnvironmentMapSizeErrorsNameTheField) {
  expectOnlyErrorOn(parseText(R"({"camera":{"kind":"equirect"},"output":{"width":512,"height":300}})"), "output.height");
  expectOnlyErrorOn(parseText(R"({"camera":{"kind":"equirect"},"output":{"width":511}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"camera":{"kind":"cubemap"},"output":{"width":64,"height":64}})"), "output.height");
  expectOnlyErrorOn(parseText(R"({"camera":{"kind":"cubemap"},"output":{"width":4096}})"), "output.width");
  expectOnlyErrorOn(parseText(R"({"camera":{"kind":"fisheye"}})"), "camera.kind");
}

TEST(PlanWork, KindsSetTheCameraAndSequencesStepTime) {
  RenderRequest base;
  base.output.width = 256;
  base.clouds.time_s = 10.0;
  auto pano = planWork(WorkKind::Panorama, base);
  ASSERT_TRUE(pano.ok()) << pano.error().message;
  ASSERT_EQ(pano->frames, 1);
  EXPECT_EQ(pano->base.camera.kind, "equirect");
  EXPECT_EQ(pano->base.output.height, 128);
  auto cube = planWork(WorkKind::Cubemap, base);
  ASSERT_TRUE(cube.ok());
  EXPECT_EQ(cube->base.output.height, 6 * 256);
  auto seq = planWork(WorkKind::Sequence, base, 3, 0.5);
  ASSERT_TRUE(seq.ok());
  ASSERT_EQ(seq->frames, 3);
  EXPECT_EQ(seq->frame(0).clouds.time_s, 10.0);
  EXPECT_EQ(seq->frame(2).clouds.time_s, 11.0);
  EXPECT_EQ(seq->frame(2).output.height, base.output.height);
  auto frame = planWork(WorkKind::Frame, base);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(canonicalText(frame->frame(0)), canonicalText(base));
}

TEST(PlanWork, BadParametersAreNamed) {
  RenderRequest base;
  auto notSequence = planWork(WorkKind::Cubemap, base, 3);
  ASSERT_FALSE(notSequence.ok());
  EXPECT_NE(notSequence.error().message.find("frames"), std::string::npos);
  for (int frames : {0, kMaxSequenceFrames + 1}) {
    auto r = planWork(WorkKind::Sequence, base, frames, 1.0);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("frames"), std::string::npos);
  }
  auto late = planWork(WorkKind::Sequence, base, 10, 2e6);
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.error().message.find("time_step_s"), std::string::npos);
  auto beforeZero = planWork(WorkKind::Sequence, base, 2, -1.0);  // time_s 0, then -1
  ASSERT_FALSE(beforeZero.ok());
  base.clouds.time_s = 5.0;
  auto backwards = planWork(WorkKind::Sequence, base, 3, -2.0);
  ASSERT_TRUE(backwards.ok());
  EXPECT_EQ(backwards->frame(2).clouds.time_s, 1.0);
  base.output.width = 4000;  // too large a cube face
  auto big = planWork(WorkKind::Cubemap, base);
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.error().message.find("output.width"), std::string::npos);
  base.output.width = 256;
  base.camera.kind = "cubemap";
  auto contradiction = planWork(WorkKind::Panorama, base);
  ASSERT_FALSE(contradiction.ok());
  EXPECT_NE(contradiction.error().message.find("camera.kind"), std::string::npos);
  EXPECT_TRUE(planWork(WorkKind::Cubemap, base).ok());
  EXPECT_FALSE(parseWorkKind("timelapse").ok());
  EXPECT_EQ(parseWorkKind("sequence").value(), WorkKind::Sequence);
}

}  // namespace
}  // namespace cumulus
