// Declarations of the cloud particle pass: the reference-particle LUTs, the particles, the
// per-frame parameters and the atmosphere (for sunlight, skylight and aerial perspective).
#include "lut/common.glsl"
#include "lib/diffusion.glsl"
#include "lib/hash.glsl"
#include "lib/silhouette.glsl"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"

#include "shared/cloud_bindings.h"

layout(std430, binding = CLOUD_BINDING_PARTICLES) readonly buffer Particles { CloudParticle particles[]; };
layout(std140, binding = CLOUD_BINDING_FRAME) uniform CloudFrame { CloudFrameParams cloudFrame; };
layout(std140, binding = CLOUD_BINDING_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_BINDING_SKY_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(binding = CLOUD_BINDING_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
layout(binding = CLOUD_BINDING_IRRADIANCE, rgba32f) uniform readonly image2D irradianceLut;
layout(binding = CLOUD_BINDING_AERIAL_INSCATTER, rgba32f) uniform readonly image3D aerialInscatterLut;
layout(binding = CLOUD_BINDING_AERIAL_TRANSMITTANCE, rgba32f) uniform readonly image3D aerialTransmittanceLut;
layout(binding = CLOUD_BINDING_SUN_DEPTH, rgba32f) uniform readonly image2D sunDepthMap;
Vec4 fetchSunDepth(IVec2 texel) { return imageLoad(sunDepthMap, texel); }
#define SUN_DEPTH_HAS_MAP
#include "lib/sun_depth.glsl"
// Written by clouds/light.comp (which defines CLOUD_SUN_GRID_WRITER), read by the particle
// shaders: a fragment stage may not write storage images on devices without
// fragmentStoresAndAtomics, so everywhere else it is read-only.
#ifdef CLOUD_SUN_GRID_WRITER
layout(binding = CLOUD_BINDING_SUN_GRID, rgba32f) uniform writeonly image2D sunGrid;
#else
layout(binding = CLOUD_BINDING_SUN_GRID, rgba32f) uniform readonly image2D sunGrid;
#endif
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
IVec2 irradianceSize() { return imageSize(irradianceLut); }
Vec3 fetchIrradiance(IVec2 p) { return imageLoad(irradianceLut, p).rgb; }
IVec3 aerialSize() { return imageSize(aerialInscatterLut); }
Vec3 fetchAerialInscatter(IVec3 p) { return imageLoad(aerialInscatterLut, p).rgb; }
Vec3 fetchAerialTransmittance(IVec3 p) { return imageLoad(aerialTransmittanceLut, p).rgb; }
#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_IRRADIANCE
#define ATMO_HAS_AERIAL
#include "lib/atmosphere.glsl"

// A world vector in a particle's unit-sphere frame: per axis, its component over that radius
// (a direction in metres becomes unit-sphere units per metre).
Vec3 toParticleUnits(CloudParticle p, Vec3 v) {
  return Vec3(dot(v, p.axisX.xyz) / p.axisX.w, dot(v, p.axisY.xyz) / p.axisY.w, dot(v, p.axisZ.xyz) / p.axisZ.w);
}

// The reference-particle LUTs along one ray entering the particle's unit sphere at `entry`
// along unit `localDir`, with the sun at unit `sunLocal` (all in its unit frame): the mean
// density along the chord (optical-depth LUT, at the particle's rotation), and where the
// homogeneous-sphere scattering LUTs are read for it (at the optical radius that density gives).
// The particle shading reads single scattering only (particleSingleScattering), clouds/light.comp
// multiple scattering only.
struct ParticleRay {
  Real density;
  Vec3 scatUnit;
  Real level;     // of the scattering LUTs
};
ParticleRay particleRay(CloudParticle p, Vec3 entry, Vec3 localDir, Vec3 sunLocal) {
  ParticleRay r;
  Vec4 unit = odRotateUnit(odUnitFromAngles(odAnglesFromRay(entry, localDir)), p.extra.x);
  r.density = sampleMeanDensity(unit, IVec4(cloudFrame.odSize));
  Real meanRadius = (p.axisX.w + p.axisY.w + p.axisZ.w) / 3.0;
  r.level = scatLevel(p.centre_m.w * max(r.density, 0.05) * meanRadius, cloudFrame.lut.x);
  r.scatUnit = scatUnitFromRay(entry, localDir, sunLocal);
  return r;
}
// Single scattering without phase, and multiple scattering, along the ray.
Real particleSingleScattering(ParticleRay r) { return sampleSingleScattering(r.scatUnit, r.level, IVec4(cloudFrame.scatSize)); }
Real particleMultipleScattering(ParticleRay r) {
  return sampleMultipleScattering(r.scatUnit, r.level, IVec4(cloudFrame.scatSize));
}

// The sun depth maps' reading (lib/sun_depth.glsl, sunDepthReadCascade) for a point of particle
// p: the near map in the image's first rows, the far one below it (sunDepthMapFrame).
SunDepthReading sunDepthRead(CloudParticle p, Vec3 point) {
  int width = imageSize(sunDepthMap).x;
  Vec3 toSun = cloudFrame.toSun.xyz, axisU = cloudFrame.shadowAxisU.xyz, axisV = cloudFrame.shadowAxisV.xyz;
  SunDepthFrame nearFrame = sunDepthMapFrame(toSun, axisU, axisV, cloudFrame.sunDepth, 0, width);
  SunDepthFrame farFrame = sunDepthMapFrame(toSun, axisU, axisV, cloudFrame.sunDepthFar, 1, width);
  return sunDepthReadCascade(nearFrame, farFrame, p.centre_m.xyz, p.axisX.xyz, p.axisY.xyz, p.axisZ.xyz, Vec3(p.axisX.w, p.axisY.w, p.axisZ.w),
                             p.extra.y, p.centre_m.w * cloudFrame.diffusion.y, point);
}

#ifdef CLOUD_SUN_GRID_WRITER
// Particle p's (index `index`) grid of sun depth readings (lib/sun_depth.glsl), written once per
// frame by clouds/light.comp: each node's value as lib/sun_depth.glsl's sunGridNodeValue has it.
void writeSunGrid(uint index, CloudParticle p) {
  Vec3 radii = Vec3(p.axisX.w, p.axisY.w, p.axisZ.w);
  for (int j = 0; j < CLOUD_SUN_GRID; ++j)
    for (int i = 0; i < CLOUD_SUN_GRID; ++i) {
      Vec3 node = sunGridNode(cloudFrame.toSun.xyz, cloudFrame.shadowAxisU.xyz, cloudFrame.shadowAxisV.xyz, p.centre_m.xyz, p.axisX.xyz,
                              p.axisY.xyz, p.axisZ.xyz, radii, p.extra.y, i, j);
      SunDepthReading r = sunDepthRead(p, node);
      imageStore(sunGrid, sunGridNodeTexel(index, i, j), sunGridNodeValue(r.light, r.overlap, exp(-p.extra.z), p.extra.z, p.extra.w));
    }
}

#else
// The grid's values (writeSunGrid) at a camera-relative point of particle p: the four nodes
// around it, interpolated bilinearly. `extent` is the particle's sunGridExtent (once per particle,
// clouds/light.comp: CloudParticleLight.scattering.zw).
Vec4 sunGridRead(CloudParticle p, uint index, Vec2 extent, Vec3 point) {
  Vec2 g = sunGridCoordinates(point, p.centre_m.xyz, cloudFrame.shadowAxisU.xyz, cloudFrame.shadowAxisV.xyz, extent);
  IVec2 c = sunGridCell(g);
  IVec2 t = sunGridNodeTexel(index, c.x, c.y);
  return sunGridInterpolate(imageLoad(sunGrid, t), imageLoad(sunGrid, t + IVec2(1, 0)), imageLoad(sunGrid, t + IVec2(0, 1)),
                            imageLoad(sunGrid, t + IVec2(1, 1)), g);
}
#endif
