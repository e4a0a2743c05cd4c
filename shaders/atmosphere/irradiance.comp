#version 460
#extension GL_GOOGLE_include_directive : require
// Sky irradiance on a horizontal surface by (sun zenith cosine, altitude).
#define READS_TRANSMITTANCE
#define READS_MULTISCATTER
#include "atmosphere/common.glsl"
layout(local_size_x = ATMO_LOCAL_SIZE, local_size_y = ATMO_LOCAL_SIZE) in;
layout(binding = ATMO_BINDING_IRRADIANCE, rgba32f) uniform writeonly image2D outLut;
void main() {
  IVec2 size = imageSize(outLut);
  IVec2 p = IVec2(gl_GlobalInvocationID.xy);
  if (p.x >= size.x || p.y >= size.y) return;
  imageStore(outLut, p, vec4(irradianceTexel(atmosphere, p, size), 1.0));
}
