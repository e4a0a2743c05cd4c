#version 460
// Test shader of the Vulkan core: writes a known pattern so that dispatch, descriptors,
// barriers and readback can be checked exactly.
#extension GL_GOOGLE_include_directive : require
#include "shared/test_bindings.h"
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = TEST_BINDING_IMAGE, rgba32f) uniform image2D img;
layout(std430, binding = TEST_BINDING_BUFFER) buffer Data { float scale; float values[]; };
void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 s = imageSize(img);
  if (p.x >= s.x || p.y >= s.y) return;
  vec4 prev = imageLoad(img, p);
  imageStore(img, p, prev + vec4(p.x, p.y, scale * values[p.y * s.x + p.x], 1.0));
}
