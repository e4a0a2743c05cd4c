#version 460
#extension GL_GOOGLE_include_directive : require
// Light shafts: the sunlight the air would scatter towards the camera but for the clouds'
// shadow. Each view ray is marched from the camera to the nearest of the ground, the nearest
// cloud and the aerial-perspective range, in CLOUD_SHAFT_STEPS segments; a segment's in-scatter
// is the difference of the aerial-perspective volume's cumulative in-scatter at its ends, and
// the fraction of it the clouds' shadow removes is read from the light-space shadow map
// (computeSunShadowMap: transmittance along the sun ray and the span the clouds occupy on it;
// a point under the span is shadowed by the whole transmittance, one inside it by a linear
// share). The volume's in-scatter includes the multiply scattered light, which shadow does not
// remove entirely; `shafts.w` (heuristic strength) scales the removal for that. At
// 1/CLOUD_SHAFT_DOWNSCALE resolution: the shafts are smooth; alpha keeps the distance marched
// for the composite's depth-aware upsample.
#include "shared/prelude.h"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"
#include "shared/cloud_lut_constants.h"
#include "shared/cloud_types.h"
#include "shared/cloud_bindings.h"
layout(local_size_x = 8, local_size_y = 8) in;
layout(std140, binding = CLOUD_SHAFT_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_SHAFT_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(std140, binding = CLOUD_SHAFT_CLOUD_FRAME) uniform CloudFrame { CloudFrameParams cloudFrame; };
layout(binding = CLOUD_SHAFT_AERIAL_INSCATTER, rgba32f) uniform readonly image3D aerialInscatterLut;
layout(binding = CLOUD_SHAFT_AERIAL_TRANSMITTANCE, rgba32f) uniform readonly image3D aerialTransmittanceLut;
layout(binding = CLOUD_SHAFT_SHADOW) uniform sampler2D shadowMap;
layout(binding = CLOUD_SHAFT_DEPTH, r32f) uniform readonly image2D cloudDepth;
layout(binding = CLOUD_SHAFT_OUT, rgba16f) uniform writeonly image2D outImage;
IVec3 aerialSize() { return imageSize(aerialInscatterLut); }
Vec3 fetchAerialInscatter(IVec3 p) { return imageLoad(aerialInscatterLut, p).rgb; }
Vec3 fetchAerialTransmittance(IVec3 p) { return imageLoad(aerialTransmittanceLut, p).rgb; }
#define ATMO_HAS_AERIAL
#include "lib/atmosphere.glsl"
layout(push_constant) uniform Push { uint hasDepth; } push;  // 0: plain alpha blending keeps no cloud depth

// The share of the sunlight at camera-relative point x that the clouds take away.
Real shadowAt(Vec3 x) {
  Vec2 uv = (Vec2(dot(x, cloudFrame.shadowAxisU.xyz), dot(x, cloudFrame.shadowAxisV.xyz)) -
             Vec2(cloudFrame.shadowAxisU.w, cloudFrame.shadowAxisV.w)) / (cloudFrame.shafts.x * cloudFrame.shafts.y);
  if (any(lessThan(uv, Vec2(0.0))) || any(greaterThan(uv, Vec2(1.0)))) return 0.0;
  Vec4 s = textureLod(shadowMap, uv, 0.0);
  Real blocked = 1.0 - s.x;
  Real w_km = dot(x, frame.sunDirection.xyz) * 1e-3;
  if (w_km <= s.y) return blocked;
  if (w_km >= s.z) return 0.0;
  return blocked * (s.z - w_km) / max(s.z - s.y, 1e-3);
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = imageSize(outImage);
  if (p.x >= size.x || p.y >= size.y) return;
  Vec2 pixel = (vec2(p) + 0.5) * frame.projection.zw / vec2(size);
  Vec3 dir = viewDirection(frame, pixel);
  Real ground = distanceToGround(atmosphere, frame.cameraPosition_m.xyz, dir);
  Real tMax = frame.aerial.x;
  if (ground >= 0.0) tMax = min(tMax, ground);
  ivec2 depthSize = imageSize(cloudDepth);
  if (push.hasDepth != 0u)
    tMax = min(tMax, imageLoad(cloudDepth, clamp(ivec2(pixel / frame.projection.zw * vec2(depthSize)), ivec2(0), depthSize - 1)).x);
  if (cloudFrame.shafts.z < 0.5) {  // off: nothing removed (and no shadow map to divide by)
    imageStore(outImage, p, vec4(0.0, 0.0, 0.0, tMax));
    return;
  }
  Vec3 removed = Vec3(0.0);
  Vec3 before = Vec3(0.0);  // cumulative in-scatter at the segment's start (none at the camera)
  AerialFootprint footprint = aerialFootprint(frame, dir);
  for (int k = 1; k <= CLOUD_SHAFT_STEPS; ++k) {
    Real t = tMax * Real(k) / Real(CLOUD_SHAFT_STEPS);
    Vec3 after = aerialAlongRay(frame, footprint, t, false).inscatter;
    Real mid = tMax * (Real(k) - 0.5) / Real(CLOUD_SHAFT_STEPS);
    removed += shadowAt(dir * mid) * max(after - before, Vec3(0.0));
    before = after;
  }
  imageStore(outImage, p, vec4(removed * cloudFrame.shafts.w, tMax));
}
