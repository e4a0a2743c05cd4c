#version 460
#extension GL_GOOGLE_include_directive : require
// Test shader: the outline functions (lib/silhouette.glsl) at given directions and seeds, to
// compare with the CPU's. Query q: xyz = a unit direction, w = a seed (an integer below 2^24);
// results[q] = (noise, its coverage at 1 - rho^2 = 0.3 with the finest transition, 0, 0).
#include "shared/prelude.h"
#include "shared/cloud_lut_constants.h"
#include "lib/hash.glsl"
#include "lib/silhouette.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = CLOUD_BINDING_QUERIES) readonly buffer Queries { vec4 queries[]; };
layout(std430, binding = CLOUD_BINDING_RESULTS) writeonly buffer Results { vec4 results[]; };
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(queries.length())) return;
  vec4 q = queries[i];
  Real n = silhouetteNoise(q.xyz, UInt(q.w));
  results[i] = vec4(n, silhouetteCoverage(0.3, n, SIL_SOFTNESS, 1.0), 0.0, 0.0);
}
