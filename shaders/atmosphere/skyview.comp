#version 460
#extension GL_GOOGLE_include_directive : require
// Per-frame sky-view table at the camera's altitude and sun elevation (air, and the lit ground).
#define READS_TRANSMITTANCE
#define READS_MULTISCATTER
#define READS_IRRADIANCE
#define USES_FRAME
#include "atmosphere/common.glsl"
layout(local_size_x = ATMO_LOCAL_SIZE, local_size_y = ATMO_LOCAL_SIZE) in;
layout(binding = ATMO_BINDING_SKYVIEW, rgba32f) uniform writeonly image2D outLut;
void main() {
  IVec2 size = imageSize(outLut);
  IVec2 p = IVec2(gl_GlobalInvocationID.xy);
  if (p.x >= size.x || p.y >= size.y) return;
  Vec3 cam = planetPosition(atmosphere, frame.cameraPosition_m.xyz);
  Real r = length(cam);
  Real muSun = dot(cam / r, frame.sunDirection.xyz);
  imageStore(outLut, p, vec4(skyViewTexel(atmosphere, r, muSun, p, size), 1.0));
}
