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

// (single scattering without phase, multiple scattering) at normalised (x, y, z) and level.
Vec2 sampleScattering(Vec3 unit, Real level, IVec4 n) {
  ScatLookup l = scatPackedLookup(unit, level, n);
  Vec2 v = Vec2(mix(texture(scatLut, l.uvw0).r, texture(scatLut, l.uvw1).r, l.weight),
                mix(texture(multipleScatLut, l.uvw0).r, texture(multipleScatLut, l.uvw1).r, l.weight));
  return Vec2(v.x * l.thinScale, v.y * l.thinScale * l.thinScale);
}
