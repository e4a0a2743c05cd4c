#version 460
#extension GL_GOOGLE_include_directive : require
// Plain back-to-front blending (the comparison mode): each particle's premultiplied
// (radiance, opacity) "over" what is behind it, by the fixed-function blender.
#include "clouds/common.glsl"
#include "clouds/shading.glsl"
layout(location = 0) in vec3 inViewPos;
layout(location = 1) flat in uint inParticle;
layout(location = 2) flat in vec4 inSunLight;
layout(location = 3) flat in vec3 inAmbient;
layout(location = 4) flat in vec3 inAerialTransmittance;
layout(location = 5) flat in vec3 inAerialInscatter;
layout(location = 6) flat in vec4 inScattering;
layout(location = 0) out vec4 outColor;

void main() {
  ParticleLight light = ParticleLight(inSunLight, inAmbient, inAerialTransmittance, inAerialInscatter, inScattering.x, inScattering.y, inScattering.zw, inParticle);
  Vec3 dir = normalize(inViewPos);
  ParticleFragment f = shadeParticle(particles[inParticle], dir, groundAlong(dir), light);
  if (!f.hit) discard;
  outColor = vec4(f.color, 1.0 - exp(-f.tau));
}
