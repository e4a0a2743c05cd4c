#version 460
#extension GL_GOOGLE_include_directive : require
// Sky background, sun disk and ground: linear radiance per pixel.
#define READS_TRANSMITTANCE
#define READS_SKYVIEW
#define USES_FRAME
#include "atmosphere/common.glsl"
layout(location = 0) out vec4 outColor;
void main() {
  // gl_FragCoord is at the pixel centre (x + 0.5, y + 0.5) with y = 0 at the top of the image.
  outColor = vec4(skyRadiance(atmosphere, frame, gl_FragCoord.xy), 1.0);
}
