// Lets one header or function body compile both as GLSL and as C++.
//
// Shared code is written against these names instead of GLSL's own types:
//   Real Vec2 Vec3 Vec4 (floating point), IVec2 IVec3 IVec4 (integer), UInt (32-bit unsigned,
//   wrapping), CUMULUS_FN (function prefix).
// In GLSL they are float/vec*/ivec*. In C++ a namespace picks the precision with
// CUMULUS_SHADER_TYPES(float) (the GPU's layout, for the structs shared with shaders) or
// CUMULUS_SHADER_TYPES(double) (the double-precision CPU references), then includes the shared
// file inside that namespace. Rules for shared code, so both compile: floating literals always
// have a '.0' (GLM will not mix int and floating operands), no in/out/inout parameters, no
// struct constructors (declare, assign fields, return), GLSL built-ins only where GLM or <cmath>
// has the same name and meaning.
#ifndef CUMULUS_SHARED_PRELUDE_H
#define CUMULUS_SHARED_PRELUDE_H

#ifdef __cplusplus
#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>
#define CUMULUS_FN inline
#define CUMULUS_SHADER_TYPES(R)            \
  using Real = R;                           \
  using Vec2 = glm::vec<2, R>;              \
  using Vec3 = glm::vec<3, R>;              \
  using Vec4 = glm::vec<4, R>;              \
  using IVec2 = glm::ivec2;                 \
  using IVec3 = glm::ivec3;                 \
  using IVec4 = glm::ivec4;                 \
  using UInt = uint32_t;                    \
  using namespace glm;                      \
  using std::sqrt; using std::exp; using std::acos; using std::asin; using std::cos; using std::sin; \
  using std::floor; using std::pow; using std::abs; using std::log; using std::log2; using std::exp2;  \
  inline Real atan(Real y, Real x) { return std::atan2(y, x); }
#else
#define Real float
#define Vec2 vec2
#define Vec3 vec3
#define Vec4 vec4
#define IVec2 ivec2
#define IVec3 ivec3
#define IVec4 ivec4
#define UInt uint
#define CUMULUS_FN
#endif

#endif
