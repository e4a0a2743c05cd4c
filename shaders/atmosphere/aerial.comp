#version 460
#extension GL_GOOGLE_include_directive : require
// Per-frame aerial-perspective volume: each invocation marches one screen cell's view ray
// through all distance slices, composing the segments front to back.
#define READS_TRANSMITTANCE
#define READS_MULTISCATTER
#define USES_FRAME
#include "atmosphere/common.glsl"
layout(local_size_x = ATMO_LOCAL_SIZE, local_size_y = ATMO_LOCAL_SIZE) in;
layout(binding = ATMO_BINDING_AERIAL_INSCATTER, rgba32f) uniform writeonly image3D outInscatter;
layout(binding = ATMO_BINDING_AERIAL_TRANSMITTANCE, rgba32f) uniform writeonly image3D outTransmittance;
void main() {
  IVec3 size = imageSize(outInscatter);
  IVec2 cell = IVec2(gl_GlobalInvocationID.xy);
  if (cell.x >= size.x || cell.y >= size.y) return;
  Vec3 dir = aerialViewDirection(frame, cell, size.xy);
  Vec3 inscatter = Vec3(0.0);
  Vec3 transmittance = Vec3(1.0);
  Real t0 = 0.0;
  for (int k = 0; k < size.z; ++k) {
    Real t1 = aerialSliceDistance(frame, k, size.z);
    ScatteringResult seg = aerialSegment(atmosphere, frame, dir, t0, t1);
    inscatter += transmittance * seg.radiance;
    transmittance *= seg.transmittance;
    t0 = t1;
    imageStore(outInscatter, IVec3(cell, k), vec4(inscatter, 1.0));
    imageStore(outTransmittance, IVec3(cell, k), vec4(transmittance, 1.0));
  }
}
