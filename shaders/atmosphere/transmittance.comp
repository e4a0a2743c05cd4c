#version 460
#extension GL_GOOGLE_include_directive : require
// Transmittance to the top of the atmosphere, by (mu, r) in Bruneton's parameterisation.
#include "atmosphere/common.glsl"
layout(local_size_x = ATMO_LOCAL_SIZE, local_size_y = ATMO_LOCAL_SIZE) in;
layout(binding = ATMO_BINDING_TRANSMITTANCE, rgba32f) uniform writeonly image2D outLut;
void main() {
  IVec2 size = imageSize(outLut);
  IVec2 p = IVec2(gl_GlobalInvocationID.xy);
  if (p.x >= size.x || p.y >= size.y) return;
  imageStore(outLut, p, vec4(transmittanceTexel(atmosphere, p, size), 1.0));
}
