#version 460
// Test shader of the Vulkan core: a long but finite loop, to check that a submission which
// outlives its timeout becomes an error instead of a hang.
layout(local_size_x = 64) in;
layout(push_constant) uniform Push { uint iterations; };
layout(std430, binding = 0) buffer Out { float values[]; };
void main() {
  float acc = float(gl_GlobalInvocationID.x);
  for (uint i = 0u; i < iterations; ++i) acc = sin(acc) * 1.0001 + 0.5;
  values[gl_GlobalInvocationID.x] = acc;
}
