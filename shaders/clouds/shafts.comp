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
//
// The same pass computes the distant flat cloud layer, which is as smooth (it is every pixel's
// cost in the composite otherwise: lavapipe runs a branch's work for every pixel). It takes
// over where the particles fade out (cloudFrame.flatFade) and goes on to the horizon: a
// spherical shell at the layer's middle altitude whose optical depth is the coverage there (a
// world-aligned, prefiltered coverage texture) x the fill fraction x a cloud's vertical optical
// thickness tau, over the slant. Its light is a two-stream slab (lib/diffusion.glsl, the one the
// particles' diffusion uses): of the sunlight and skylight E reaching a cloud, a conservative
// slab reflects (1 - T) and transmits T, each spread as L = E x fraction / pi, seen from above or
// below. The air in front attenuates it by the transmittance along the ray
// and, beyond the aerial-perspective volume's range, fills in towards the sky's own radiance in
// that direction (in-scatter ~ (1 - T) L_sky, the "haze is the sky's colour" approximation),
// which is how distant clouds fade into the horizon haze. With k = fade x opacity x air, the
// composite makes behind = sky + k (L - sky) = sky x (1 - K) + E from K = k and E = k L.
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
layout(binding = CLOUD_SHAFT_COVERAGE) uniform sampler2D coverageMap;
layout(binding = CLOUD_SHAFT_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
layout(binding = CLOUD_SHAFT_IRRADIANCE, rgba32f) uniform readonly image2D irradianceLut;
layout(binding = CLOUD_SHAFT_FLAT_K, rgba16f) uniform writeonly image2D outFlatK;
layout(binding = CLOUD_SHAFT_FLAT_E, rgba16f) uniform writeonly image2D outFlatE;
IVec3 aerialSize() { return imageSize(aerialInscatterLut); }
Vec3 fetchAerialInscatter(IVec3 p) { return imageLoad(aerialInscatterLut, p).rgb; }
Vec3 fetchAerialTransmittance(IVec3 p) { return imageLoad(aerialTransmittanceLut, p).rgb; }
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
IVec2 irradianceSize() { return imageSize(irradianceLut); }
Vec3 fetchIrradiance(IVec2 p) { return imageLoad(irradianceLut, p).rgb; }
#define ATMO_HAS_AERIAL
#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_IRRADIANCE
#include "lib/atmosphere.glsl"
#include "lib/diffusion.glsl"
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

struct FlatLayer {
  Vec3 k;         // fade x opacity x air transmittance
  Vec3 radiance;  // the slab's radiance
};

// The flat layer along dir (ground: the distance to the ground, 3e38 when the ray misses it).
FlatLayer flatLayerAlong(Vec3 dir, Real ground) {
  FlatLayer none;
  none.k = Vec3(0.0);
  none.radiance = Vec3(0.0);
  if (cloudFrame.flatLayer.z < 0.5) return none;
  Vec3 cam = planetPosition(atmosphere, frame.cameraPosition_m.xyz);
  Real r = length(cam), mu = dot(cam, dir) / r;
  Real R = atmosphere.bottomRadius_m + cloudFrame.flatLayer.x;
  Real c = (r - R) * (r + R);  // > 0 above the layer
  Real disc = (r * mu) * (r * mu) - c;
  if (disc < 0.0 || (c >= 0.0 && mu >= 0.0)) return none;
  Real q = sqrt(disc);
  // Below: the far root; above: the near one, as c / (far root) without cancellation.
  Real t = c < 0.0 ? -r * mu + q : c / (-r * mu + q);
  if (t >= ground) return none;
  Real fade = smoothstep(cloudFrame.flatFade.x, cloudFrame.flatFade.y, t);
  Vec3 world = frame.cameraPosition_m.xyz + dir * t;
  // The coverage texture reaches 4 cut-offs from the camera; beyond it, towards a horizon that
  // lies further from above the layer (~200 km from 5 km up), the layer has the texture's mean
  // coverage (cloudFrame.flatFade.z), crossfaded over the texture's outer tenth: the layer ended
  // at the texture's square edge, which drew its top edge against the sky in steps.
  Vec2 uv = (world.xz - cloudFrame.coverageMap.xy) / (cloudFrame.coverageMap.z * cloudFrame.coverageMap.w);
  Real inGrid = smoothstep(0.0, 0.1, min(min(uv.x, uv.y), min(1.0 - uv.x, 1.0 - uv.y)));
  Real coverage = mix(cloudFrame.flatFade.z, textureLod(coverageMap, uv, 0.0).r, inGrid);
  Vec3 up = normalize(planetPosition(atmosphere, world));
  Real slant = max(abs(dot(up, dir)), 0.05);
  Real tauCloud = cloudFrame.flatLayer.y;
  Real opacity = 1.0 - exp(-min(coverage * cloudFrame.flatLayer.w * tauCloud / slant, 30.0));
  PointLight light = lightAtPoint(atmosphere, world, cloudFrame.toSun.xyz);
  Vec3 irradiance = atmosphere.solarIrradiance * light.sunTransmittance * max(dot(up, cloudFrame.toSun.xyz), 0.0) +
                    light.skyIrradiance;
  Real transmitted = 1.0 - diffuseFluxes(0.0, tauCloud, cloudFrame.diffusion.x).y;
  Real fromAbove = dot(up, dir) < 0.0 ? 1.0 : 0.0;
  FlatLayer l;
  l.radiance = irradiance * (mix(transmitted, 1.0 - transmitted, fromAbove) / ATMO_PI);
  // Seen from above the layer the ray goes on to the ground: the transmittance ratio must be
  // taken on that branch (the sky branch clamps both ends to the horizon, giving no air at all).
  l.k = (fade * opacity) * transmittanceAlongRay(atmosphere, r, mu, t, rayIntersectsGround(atmosphere, r, mu));
  return l;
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
  FlatLayer layer = flatLayerAlong(dir, ground >= 0.0 ? ground : 3.0e38);
  imageStore(outFlatK, p, vec4(layer.k, ground >= 0.0 ? 1.0 : 0.0));
  imageStore(outFlatE, p, vec4(layer.k * layer.radiance, 0.0));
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
