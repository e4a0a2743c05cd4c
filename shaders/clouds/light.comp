#version 460
#extension GL_GOOGLE_include_directive : require
// Once per particle: the sunlight reaching it through the air (and the occlusion found on the
// CPU), the ambient light, and the air between it and the camera. Every pixel of the particle
// uses the same values (the particle is small against the scale these vary on).
#include "clouds/common.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = CLOUD_BINDING_PARTICLE_LIGHT) writeonly buffer Lights { CloudParticleLight lights[]; };
layout(push_constant) uniform Push { uint count; } push;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= push.count) return;
  CloudParticle p = particles[i];
  Vec3 world = p.centre_m.xyz + frame.cameraPosition_m.xyz;
  PointLight light = lightAtPoint(atmosphere, world, cloudFrame.toSun.xyz);
  CloudParticleLight o;
  o.sun = Vec4(atmosphere.solarIrradiance * light.sunTransmittance, p.extra.z);
  // Ambient light as an isotropic radiance: the sky above (its irradiance E_sky) and the lit
  // ground below (albedo x what reaches the ground), each hemisphere L = E / pi, averaged.
  Vec3 groundPoint = Vec3(world.x, 0.0, world.z);
  PointLight ground = lightAtPoint(atmosphere, groundPoint, cloudFrame.toSun.xyz);
  Real muSunGround = max(dot(normalize(planetPosition(atmosphere, groundPoint)), cloudFrame.toSun.xyz), 0.0);
  Vec3 fromBelow = atmosphere.groundAlbedo * (atmosphere.solarIrradiance * ground.sunTransmittance * muSunGround + ground.skyIrradiance);
  o.ambient = Vec4((light.skyIrradiance + fromBelow) / (2.0 * ATMO_PI), 0.0);
  AerialSample ap = aerialPerspectiveAt(frame, world);
  o.aerialTransmittance = Vec4(ap.transmittance, 0.0);
  o.aerialInscatter = Vec4(ap.inscatter, 0.0);
  lights[i] = o;
}
