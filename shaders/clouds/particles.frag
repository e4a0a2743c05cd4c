#version 460
#extension GL_GOOGLE_include_directive : require
// Plain back-to-front blending (the comparison mode): each particle's premultiplied
// (radiance, opacity) "over" what is behind it, by the fixed-function blender.
#include "clouds/common.glsl"
#include "clouds/shading.glsl"
#include "clouds/particle_varyings.glsl"
layout(location = 0) out vec4 outColor;

void main() {
  Vec3 dir = normalize(varyingViewPos);
  ParticleFragment f = shadeParticle(particleOfFragment(), dir, groundAlong(dir), lightOfFragment());
  if (!f.hit) discard;
  outColor = vec4(f.color, 1.0 - exp(-f.tau));
}
