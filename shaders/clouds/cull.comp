#version 460
#extension GL_GOOGLE_include_directive : require
// Ordered compaction of the particles in view, feeding the indirect particle draw. One
// workgroup walks the particles (back to front) a chunk at a time; each invocation tests one
// against the frustum, a shared-memory prefix sum gives each visible particle its slot, so the
// compacted list keeps the back-to-front order and the same request gives the same list.
#include "clouds/common.glsl"
#include "lib/cull.glsl"
layout(local_size_x = CLOUD_CULL_GROUP) in;
layout(std430, binding = CLOUD_BINDING_VISIBLE) writeonly buffer Visible { uint visible[]; };
layout(std430, binding = CLOUD_BINDING_DRAW) writeonly buffer Draw { uint draw[4]; };  // VkDrawIndirectCommand
layout(push_constant) uniform Push { uint count; } push;
shared uint sums[CLOUD_CULL_GROUP];

void main() {
  uint t = gl_LocalInvocationIndex;
  uint base = 0u;
  for (uint chunk = 0u; chunk < push.count; chunk += CLOUD_CULL_GROUP) {
    uint i = chunk + t;
    bool inView = false;
    if (i < push.count) {
      CloudParticle p = particles[i];
      Real radius = max(max(p.axisX.w, p.axisY.w), p.axisZ.w);
      inView = sphereInFrustum(cloudFrame.clipFromView0, cloudFrame.clipFromView1, cloudFrame.clipFromView2,
                               cloudFrame.clipFromView3, p.centre_m.xyz, radius);
    }
    sums[t] = inView ? 1u : 0u;
    barrier();
    // Inclusive scan (Hillis-Steele).
    for (uint offset = 1u; offset < CLOUD_CULL_GROUP; offset <<= 1u) {
      uint add = t >= offset ? sums[t - offset] : 0u;
      barrier();
      sums[t] += add;
      barrier();
    }
    if (inView) visible[base + sums[t] - 1u] = i;
    base += sums[CLOUD_CULL_GROUP - 1];
    barrier();
  }
  if (t == 0u) {
    draw[0] = uint(PROXY_VERTICES);  // vertices: one proxy's fan (lib/particle.glsl)
    draw[1] = base;  // instances: the particles in view
    draw[2] = 0u;
    draw[3] = 0u;
  }
}
