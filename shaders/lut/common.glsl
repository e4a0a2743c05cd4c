// Declarations shared by the reference-particle passes.
#include "shared/prelude.h"
#include "shared/cloud_lut_constants.h"
#include "shared/cloud_types.h"
#include "lib/particle.glsl"

layout(binding = CLOUD_BINDING_OD) uniform sampler3D odLut;
layout(binding = CLOUD_BINDING_SCAT) uniform sampler3D scatLut;
layout(binding = CLOUD_BINDING_SCAT_MULTIPLE) uniform sampler3D multipleScatLut;

// The optical-depth LUT's mean density at normalised 4D coordinates (a, b, c, d): two trilinear
// fetches (the texture holds only that channel).
Real sampleMeanDensity(Vec4 unit, IVec4 n) {
  PackedLookup l = odPackedLookup(unit, n);
  return mix(texture(odLut, l.uvw0).r, texture(odLut, l.uvw1).r, l.weight);
}

// Single scattering without phase, and multiple scattering, at normalised (x, y, z) and level:
// each from its own texture, so a caller that needs one fetches only that one.
Real sampleSingleScattering(Vec3 unit, Real level, IVec4 n) {
  ScatLookup l = scatPackedLookup(unit, level, n);
  return mix(texture(scatLut, l.uvw0).r, texture(scatLut, l.uvw1).r, l.weight) * l.thinScale;
}
Real sampleMultipleScattering(Vec3 unit, Real level, IVec4 n) {
  ScatLookup l = scatPackedLookup(unit, level, n);
  return mix(texture(multipleScatLut, l.uvw0).r, texture(multipleScatLut, l.uvw1).r, l.weight) * (l.thinScale * l.thinScale);
}
// Both: (single, multiple).
Vec2 sampleScattering(Vec3 unit, Real level, IVec4 n) {
  return Vec2(sampleSingleScattering(unit, level, n), sampleMultipleScattering(unit, level, n));
}
