#version 460
#extension GL_GOOGLE_include_directive : require
// Final image: the clouds (premultiplied, over) in front of the distant flat cloud layer and
// the sky (with the sun disk and the ground), which they hide.
//
// The particles may have been drawn at a lower resolution: each output pixel takes the bilinear
// footprint of the four nearest cloud texels, and a texel whose nearest cloud lies beyond this
// pixel's ground (depth-aware: the planet is the scene's only opaque surface) adds nothing
// there, so clouds do not bleed over the ground's horizon seen from above. Premultiplied values
// interpolate without dark or bright fringes.
//
// The flat layer takes over where the particles fade out (cloudFrame.flatFade) and goes on to
// the horizon: a spherical shell at the layer's middle altitude whose optical depth is the
// coverage there (a world-aligned, prefiltered coverage texture) x the fill fraction x a
// cloud's vertical optical thickness tau, over the slant. Its light is a two-stream slab: of
// the sunlight and skylight E reaching a cloud, a thick conservative slab reflects (1 - T) and
// transmits T = 1 / (1 + 0.75 (1 - g) tau) (g = 0.85, cloud droplets), each spread as
// L = E x fraction / pi, seen from above or below. The air in front attenuates it by the transmittance along the ray and, beyond the
// aerial-perspective volume's range, fills in towards the sky's own radiance in that direction
// (in-scatter ~ (1 - T) L_sky, the "haze is the sky's colour" approximation), which is how
// distant clouds fade into the horizon haze.
#include "shared/prelude.h"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"
#include "shared/cloud_lut_constants.h"
#include "shared/cloud_types.h"
#include "shared/cloud_bindings.h"
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = CLOUD_COMPOSITE_SKYVIEW, rgba32f) uniform readonly image2D skyViewLut;
layout(binding = CLOUD_COMPOSITE_CLOUDS, rgba16f) uniform readonly image2D cloudImage;
layout(binding = CLOUD_COMPOSITE_DEPTH, r32f) uniform readonly image2D cloudDepth;
layout(binding = CLOUD_COMPOSITE_OUT, rgba32f) uniform writeonly image2D outImage;
layout(std140, binding = CLOUD_COMPOSITE_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_COMPOSITE_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(std140, binding = CLOUD_COMPOSITE_CLOUD_FRAME) uniform CloudFrame { CloudFrameParams cloudFrame; };
layout(binding = CLOUD_COMPOSITE_COVERAGE) uniform sampler2D coverageMap;
layout(binding = CLOUD_COMPOSITE_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
layout(binding = CLOUD_COMPOSITE_IRRADIANCE, rgba32f) uniform readonly image2D irradianceLut;
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
IVec2 irradianceSize() { return imageSize(irradianceLut); }
Vec3 fetchIrradiance(IVec2 p) { return imageLoad(irradianceLut, p).rgb; }
IVec2 skyViewSize() { return imageSize(skyViewLut); }
Vec3 fetchSkyView(IVec2 p) { return imageLoad(skyViewLut, p).rgb; }
#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_IRRADIANCE
#define ATMO_HAS_SKYVIEW
#include "lib/atmosphere.glsl"
layout(binding = CLOUD_COMPOSITE_SHAFTS, rgba16f) uniform readonly image2D shaftImage;
layout(push_constant) uniform Push { uint hasDepth; } push;
// lavapipe runs every side of a branch (masked), so each upsample below is one 4-tap loop of
// image loads that serves every pixel, rather than a cheap path plus a depth-aware one.

// The in-scatter the clouds' shadow removes (clouds/shafts.comp), bilinear from its resolution
// over the taps whose marched distance is not much longer than this pixel's (`reach`): at the
// horizon a sky tap (32 km of air) must not darken the ground below it (a few km). A sky pixel
// (reach = the aerial range) rejects no tap: plain bilinear.
Vec3 shaftsAt(ivec2 p, ivec2 s, Real reach) {
  ivec2 low = imageSize(shaftImage);
  vec2 t = (vec2(p) + 0.5) / vec2(s) * vec2(low) - 0.5;
  ivec2 i0 = ivec2(floor(t));
  vec2 f = t - vec2(i0);
  Vec3 sum = Vec3(0.0);
  Real weights = 0.0;
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    vec4 tap = imageLoad(shaftImage, clamp(i0 + o, ivec2(0), low - 1));
    if (tap.a > 1.25 * reach + 100.0) w *= 1e-3;
    sum += w * tap.rgb;
    weights += w;
  }
  return sum / max(weights, 1e-9);
}

const Real kFlatAsymmetry = 0.85;
const Real kMaxShaftShare = 0.5;

// The sky behind the particles: the sky image, with the flat layer where it is.
Vec3 background(Vec3 sky, Vec3 dir, Real ground) {
  if (cloudFrame.flatLayer.z < 0.5) return sky;
  Vec3 cam = planetPosition(atmosphere, frame.cameraPosition_m.xyz);
  Real r = length(cam), mu = dot(cam, dir) / r;
  Real R = atmosphere.bottomRadius_m + cloudFrame.flatLayer.x;
  Real c = (r - R) * (r + R);  // > 0 above the layer
  Real disc = (r * mu) * (r * mu) - c;
  if (disc < 0.0 || (c >= 0.0 && mu >= 0.0)) return sky;
  Real q = sqrt(disc);
  // Below: the far root; above: the near one, as c / (far root) without cancellation.
  Real t = c < 0.0 ? -r * mu + q : c / (-r * mu + q);
  if (t >= ground) return sky;
  Real fade = smoothstep(cloudFrame.flatFade.x, cloudFrame.flatFade.y, t);
  if (fade <= 0.0) return sky;
  Vec3 world = frame.cameraPosition_m.xyz + dir * t;
  Vec2 uv = (world.xz - cloudFrame.coverageMap.xy) / (cloudFrame.coverageMap.z * cloudFrame.coverageMap.w);
  if (any(lessThan(uv, Vec2(0.0))) || any(greaterThan(uv, Vec2(1.0)))) return sky;
  Real coverage = textureLod(coverageMap, uv, 0.0).r;
  Vec3 up = normalize(planetPosition(atmosphere, world));
  Real slant = max(abs(dot(up, dir)), 0.05);
  Real tauCloud = cloudFrame.flatLayer.y;
  Real opacity = 1.0 - exp(-min(coverage * cloudFrame.flatLayer.w * tauCloud / slant, 30.0));
  PointLight light = lightAtPoint(atmosphere, world, cloudFrame.toSun.xyz);
  Vec3 irradiance = atmosphere.solarIrradiance * light.sunTransmittance * max(dot(up, cloudFrame.toSun.xyz), 0.0) +
                    light.skyIrradiance;
  Real transmitted = 1.0 / (1.0 + 0.75 * (1.0 - kFlatAsymmetry) * tauCloud);
  Real fromAbove = dot(up, dir) < 0.0 ? 1.0 : 0.0;
  Vec3 radiance = irradiance * (mix(transmitted, 1.0 - transmitted, fromAbove) / ATMO_PI);
  // Seen from above the layer the ray goes on to the ground: the transmittance ratio must be
  // taken on that branch (the sky branch clamps both ends to the horizon, giving no air at all).
  Vec3 air = transmittanceAlongRay(atmosphere, r, mu, t, rayIntersectsGround(atmosphere, r, mu));
  return sky + (fade * opacity) * air * (radiance - sky);
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 s = imageSize(outImage);
  if (p.x >= s.x || p.y >= s.y) return;
  Vec3 dir = viewDirection(frame, vec2(p) + 0.5);
  Real ground = distanceToGround(atmosphere, frame.cameraPosition_m.xyz, dir);
  if (ground < 0.0) ground = 3.0e38;
  // The clouds: bilinear over the texels whose nearest cloud is in front of this pixel's ground
  // (at full resolution the one texel, which the particles' ground cut already passed).
  ivec2 low = imageSize(cloudImage);
  vec2 t = (vec2(p) + 0.5) / vec2(s) * vec2(low) - 0.5;
  ivec2 i0 = ivec2(floor(t));
  vec2 f = t - vec2(i0);
  vec4 cloud = vec4(0.0);
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    ivec2 q = clamp(i0 + o, ivec2(0), low - 1);
    float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    bool visible = push.hasDepth == 0u || imageLoad(cloudDepth, q).x < ground;
    if (visible) cloud += w * imageLoad(cloudImage, q);
  }
  // The sky is evaluated here (the same skyRadiance as the sky pass), not read from a sky
  // image: a cloud frame skips the sky pass and its full-resolution image.
  Vec3 behind = background(skyRadiance(atmosphere, frame, dir), dir, ground);
  // Light shafts: the air in front of everything scatters less where the clouds shade it. The
  // removal comes from the aerial-perspective volume, whose in-scatter towards a low sun can
  // exceed what the coarser sky-view table put into the pixel; capped at kMaxShaftShare of the
  // pixel per channel, so it darkens without turning the hue (a channel clamped to zero).
  Vec3 color = cloud.rgb + behind * (1.0 - cloud.a);
  color -= min(shaftsAt(p, s, min(ground, frame.aerial.x)), kMaxShaftShare * color);
  imageStore(outImage, p, vec4(color, 1.0));
}
