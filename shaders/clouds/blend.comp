#version 460
#extension GL_GOOGLE_include_directive : require
// Volume-aware blending without rasterization-order attachment access: one invocation per
// pixel walks its screen tile's particle list (back to front, as binned on the CPU), shades
// each particle it hits and merges it into the pixel's open layer in registers, then resolves.
// The same functions as the raster path (clouds/shading.glsl, lib/volume_blend.glsl). The
// tile's particles are staged through shared memory, one per invocation at a time.
#include "clouds/common.glsl"
#include "clouds/shading.glsl"
#include "lib/volume_blend.glsl"
#define GROUP (CLOUD_TILE_SIZE * CLOUD_TILE_SIZE)
layout(local_size_x = CLOUD_TILE_SIZE, local_size_y = CLOUD_TILE_SIZE) in;
layout(std430, binding = CLOUD_BINDING_PARTICLE_LIGHT) readonly buffer Lights { CloudParticleLight lights[]; };
layout(std430, binding = CLOUD_BINDING_TILE_OFFSETS) readonly buffer TileOffsets { uint tileOffsets[]; };
layout(std430, binding = CLOUD_BINDING_TILE_PARTICLES) readonly buffer TileParticles { uint tileParticles[]; };
layout(binding = CLOUD_BINDING_TILE_CLOUDS, rgba16f) uniform writeonly image2D cloudImage;
layout(binding = CLOUD_BINDING_TILE_DEPTH, r32f) uniform writeonly image2D cloudDepth;
shared CloudParticle stagedParticles[GROUP];
shared CloudParticleLight stagedLights[GROUP];
shared uint stagedIndices[GROUP];

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = imageSize(cloudImage);
  bool inside = p.x < size.x && p.y < size.y;  // no early return: every invocation stages
  // The ray through this pixel's centre at the clouds' resolution (frame.projection.zw is the
  // output size).
  Vec3 dir = viewDirection(frame, (vec2(p) + 0.5) * frame.projection.zw / vec2(size));
  Real ground = groundAlong(dir);
  uint tilesX = (uint(size.x) + CLOUD_TILE_SIZE - 1) / CLOUD_TILE_SIZE;
  uint tile = gl_WorkGroupID.y * tilesX + gl_WorkGroupID.x;
  uint begin = tileOffsets[tile], end = tileOffsets[tile + 1];
  VolumeBlendState s = vbEmpty();
  for (uint base = begin; base < end; base += GROUP) {
    uint k = base + gl_LocalInvocationIndex;
    if (k < end) {
      uint i = tileParticles[k];
      stagedParticles[gl_LocalInvocationIndex] = particles[i];
      stagedLights[gl_LocalInvocationIndex] = lights[i];
      stagedIndices[gl_LocalInvocationIndex] = i;
    }
    barrier();
    uint n = min(uint(GROUP), end - base);
    for (uint j = 0; j < n; ++j) {
      CloudParticleLight l = stagedLights[j];
      ParticleLight light = ParticleLight(l.sun, l.ambient.rgb, l.aerialTransmittance.rgb, l.aerialInscatter.rgb, l.scattering.x, l.scattering.y, l.scattering.zw, stagedIndices[j]);
      ParticleFragment f = shadeParticle(stagedParticles[j], dir, ground, light);
      if (f.hit) s = vbAdd(s, vbLayer(f.front_m, f.back_m, f.tau, f.color));
    }
    barrier();
  }
  if (!inside) return;
  vec4 r = vbResolve(s);
  imageStore(cloudImage, p, vec4(r.rgb, 1.0 - r.a));
  imageStore(cloudDepth, p, vec4(s.open.tau > 0.0 ? s.open.front_m : 3.0e38));
}
