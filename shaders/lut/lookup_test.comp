#version 460
#extension GL_GOOGLE_include_directive : require
// Test shader: the GPU's 4D lookups at given coordinates, to compare with the CPU's 4D
// interpolation. Query q: xyzw = optical-depth coordinates; results[q] = (mean density, 0, scat.rg)
// with the scattering lookup at (q.xyz, level = q.w * (levels - 1)).
#include "lut/common.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = CLOUD_BINDING_QUERIES) readonly buffer Queries { ivec4 odSize; ivec4 scatSize; vec4 queries[]; };
layout(std430, binding = CLOUD_BINDING_RESULTS) writeonly buffer Results { vec4 results[]; };
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(queries.length())) return;
  vec4 q = queries[i];
  float density = sampleMeanDensity(q, odSize);
  vec2 sc = sampleScattering(q.xyz, q.w * float(scatSize.w - 1), scatSize);
  results[i] = vec4(density, 0.0, sc);
}
