#version 460
#extension GL_GOOGLE_include_directive : require
// Once per particle: the sunlight reaching it through the air (and the occlusion found on the
// CPU), its multiple scattering per unit opacity, the ambient light, and the air between it and
// the camera. Every pixel of the particle
// uses the same values (the particle is small against the scale these vary on).
#define CLOUD_SUN_GRID_WRITER
#include "clouds/common.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = CLOUD_BINDING_PARTICLE_LIGHT) writeonly buffer Lights { CloudParticleLight lights[]; };
layout(push_constant) uniform Push { uint count; } push;

// The multiple-scattering LUT per unit opacity, over the particle's disc as the camera sees it:
// the LUT along rays through equal-area points of the disc (a golden-angle spiral; the outermost
// kept 2 % inside the rim, where the LUT's entry angle clamps), summed, over their opacities
// summed. clouds/shading.glsl explains why each pixel gets this mean and not its own ray's value.
// The disc is the whole ellipsoid's: the flat base's cut is left out of the mean, and a camera
// inside the particle takes it as seen from outside, in the direction of its centre.
const int MS_DISC_SAMPLES = 12;
const Real GOLDEN_ANGLE = 2.39996323;

Real meanMultipleScatteringPerOpacity(CloudParticle p) {
  // Seen from the camera (any direction will do for a camera at the centre).
  Vec3 dir = dot(p.centre_m.xyz, p.centre_m.xyz) > 1e-6 ? normalize(p.centre_m.xyz) : Vec3(0.0, 1.0, 0.0);
  Vec3 dq = toParticleUnits(p, dir);
  Vec3 localDir = normalize(dq);
  Real metresPerUnit = 1.0 / length(dq);
  Vec3 sunLocal = normalize(toParticleUnits(p, cloudFrame.toSun.xyz));
  Vec3 t1 = normalize(abs(localDir.y) < 0.9 ? cross(localDir, Vec3(0.0, 1.0, 0.0)) : cross(localDir, Vec3(1.0, 0.0, 0.0)));
  Vec3 t2 = cross(localDir, t1);
  Real sigma = p.centre_m.w;
  Real sumMultiple = 0.0, sumOpacity = 0.0;
  for (int i = 0; i < MS_DISC_SAMPLES; ++i) {
    Real r = 0.98 * sqrt((Real(i) + 0.5) / Real(MS_DISC_SAMPLES));
    Real phi = GOLDEN_ANGLE * Real(i);
    Vec3 entry = (t1 * cos(phi) + t2 * sin(phi)) * r - localDir * sqrt(1.0 - r * r);
    // The lookup clouds/shading.glsl makes for a pixel.
    ParticleRay ray = particleRay(p, entry, localDir, sunLocal);
    sumMultiple += particleMultipleScattering(ray);
    sumOpacity += 1.0 - exp(-sigma * ray.density * 2.0 * sqrt(1.0 - r * r) * metresPerUnit);
  }
  return sumOpacity > 1e-6 ? sumMultiple / sumOpacity : 0.0;
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= push.count) return;
  CloudParticle p = particles[i];
  Vec3 world = p.centre_m.xyz + frame.cameraPosition_m.xyz;
  PointLight light = lightAtPoint(atmosphere, world, cloudFrame.toSun.xyz);
  CloudParticleLight o;
  o.sun = Vec4(atmosphere.solarIrradiance * light.sunTransmittance, exp(-p.extra.z));
  // Ambient light as an isotropic radiance: the sky above (its irradiance E_sky) and the lit
  // ground below (albedo x what reaches the ground), each hemisphere L = E / pi, averaged.
  Vec3 groundPoint = Vec3(world.x, 0.0, world.z);
  PointLight ground = lightAtPoint(atmosphere, groundPoint, cloudFrame.toSun.xyz);
  Real muSunGround = max(dot(normalize(planetPosition(atmosphere, groundPoint)), cloudFrame.toSun.xyz), 0.0);
  Vec3 fromBelow = atmosphere.groundAlbedo * (atmosphere.solarIrradiance * ground.sunTransmittance * muSunGround + ground.skyIrradiance);
  // Each crosses the rest of the cloud on its side first, as diffuse light through a slab
  // (lib/diffusion.glsl): the other particles above and below (the particle's own attenuation is
  // its opacity, which the shading multiplies in). The ground's light is taken as if no cloud
  // shaded the ground (the shadow is the shafts' map, not read here).
  Real g = cloudFrame.diffusion.x;
  o.ambient = Vec4((light.skyIrradiance * diffuseTransmission(p.column.x, g) + fromBelow * diffuseTransmission(p.column.y, g)) /
                       (2.0 * ATMO_PI),
                   0.0);
  AerialSample ap = aerialPerspectiveAt(frame, world);
  o.aerialTransmittance = Vec4(ap.transmittance, 0.0);
  o.aerialInscatter = Vec4(ap.inscatter, 0.0);
  // The rate at which the light diffusing through the cloud leaves through its sides on the way
  // from the sun (lib/diffusion.glsl, lateralLeakRate): the layer's vertical column through the
  // particle, the others' above and below it (the walk's) and its own.
  Real tauVertical = p.column.x + p.column.y + particleVerticalDepth(p.centre_m.w * cloudFrame.diffusion.y, p.axisY.w, p.extra.y);
  Real leakRate = lateralLeakRate(dot(cloudFrame.toSun.xyz, p.axisY.xyz), tauVertical, g);
  // The particle's extent across the sun, which every fragment's grid reading needs.
  Vec2 gridExtent = sunGridExtent(cloudFrame.shadowAxisU.xyz, cloudFrame.shadowAxisV.xyz, p.axisX.xyz, p.axisY.xyz, p.axisZ.xyz,
                                  Vec3(p.axisX.w, p.axisY.w, p.axisZ.w));
  o.scattering = Vec4(meanMultipleScatteringPerOpacity(p), leakRate, gridExtent);
  lights[i] = o;
  writeSunGrid(i, p);
}
