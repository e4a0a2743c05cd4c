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
// The distant flat cloud layer (clouds/shafts.comp) arrives at 1/4 resolution as K and E,
// behind = sky x (1 - K) + E, upsampled for each side of the horizon from the taps on that side
// (the layer is smooth; the horizon is the one sharp edge in it), and the two sides are blended
// by the share of the pixel each covers, as the sky's are (skyRadianceSides).
#include "shared/prelude.h"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"
#include "shared/cloud_bindings.h"
// 64 x 4 rather than 8 x 8: measured 4 % (quiet machine) to 13 % (loaded) cheaper on lavapipe,
// same image; renderer/clouds/cloud_pass.cpp dispatches with the same size.
layout(local_size_x = CLOUD_COMPOSITE_GROUP_X, local_size_y = CLOUD_COMPOSITE_GROUP_Y) in;
layout(binding = CLOUD_COMPOSITE_SKYVIEW, rgba32f) uniform readonly image2D skyViewLut;
layout(binding = CLOUD_COMPOSITE_CLOUDS, rgba16f) uniform readonly image2D cloudImage;
layout(binding = CLOUD_COMPOSITE_DEPTH, r32f) uniform readonly image2D cloudDepth;
layout(binding = CLOUD_COMPOSITE_OUT, rgba32f) uniform writeonly image2D outImage;
layout(std140, binding = CLOUD_COMPOSITE_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_COMPOSITE_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(binding = CLOUD_COMPOSITE_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
layout(binding = CLOUD_COMPOSITE_FLAT_K, rgba16f) uniform readonly image2D flatK;
layout(binding = CLOUD_COMPOSITE_FLAT_E, rgba16f) uniform readonly image2D flatE;
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
IVec2 skyViewSize() { return imageSize(skyViewLut); }
Vec3 fetchSkyView(IVec2 p) { return imageLoad(skyViewLut, p).rgb; }
#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_SKYVIEW
#include "lib/atmosphere.glsl"
layout(binding = CLOUD_COMPOSITE_SHAFTS, rgba16f) uniform readonly image2D shaftImage;
layout(push_constant) uniform Push { uint hasDepth; } push;
// lavapipe runs every side of a branch (masked), so each upsample below is one 4-tap loop of
// image loads that serves every pixel, rather than a cheap path plus a depth-aware one.

// What the 1/4-resolution pass (clouds/shafts.comp) left for this pixel, bilinear over its
// taps: the in-scatter the clouds' shadow removes, over the taps whose marched distance is not
// much longer than this pixel's (`reach`: at the horizon a sky tap's 32 km of air must not
// darken the ground below it, a few km; a sky pixel rejects none), and the flat layer's K and
// E on each side of the horizon, over the taps on that side.
const Real kMaxShaftShare = 0.5;

struct LowRes {
  Vec3 shafts;
  Vec3 flatK, flatE;              // the flat layer over the taps in the sky
  Vec3 groundFlatK, groundFlatE;  // over the taps on the ground
};
LowRes lowResAt(ivec2 p, ivec2 s, Real reach) {
  ivec2 low = imageSize(shaftImage);
  vec2 t = (vec2(p) + 0.5) / vec2(s) * vec2(low) - 0.5;
  ivec2 i0 = ivec2(floor(t));
  vec2 f = t - vec2(i0);
  LowRes r;
  r.shafts = Vec3(0.0);
  r.flatK = Vec3(0.0);
  r.flatE = Vec3(0.0);
  r.groundFlatK = Vec3(0.0);
  r.groundFlatE = Vec3(0.0);
  Real shaftWeights = 0.0, flatWeights = 0.0, groundFlatWeights = 0.0;
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    ivec2 q = clamp(i0 + o, ivec2(0), low - 1);
    float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    vec4 tap = imageLoad(shaftImage, q);
    float ws = tap.a > 1.25 * reach + 100.0 ? 1e-3 * w : w;
    r.shafts += ws * tap.rgb;
    shaftWeights += ws;
    vec4 k4 = imageLoad(flatK, q);  // a > 0.5: a tap on the ground
    vec3 e = imageLoad(flatE, q).rgb;
    float wf = k4.a > 0.5 ? 1e-3 * w : w;
    float wg = k4.a > 0.5 ? w : 1e-3 * w;
    r.flatK += wf * k4.rgb;
    r.flatE += wf * e;
    flatWeights += wf;
    r.groundFlatK += wg * k4.rgb;
    r.groundFlatE += wg * e;
    groundFlatWeights += wg;
  }
  r.shafts /= max(shaftWeights, 1e-9);
  r.flatK /= max(flatWeights, 1e-9);
  r.flatE /= max(flatWeights, 1e-9);
  r.groundFlatK /= max(groundFlatWeights, 1e-9);
  r.groundFlatE /= max(groundFlatWeights, 1e-9);
  return r;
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
  // The sky is evaluated here (skyRadianceSides, as the sky pass's skyRadiance), not read from
  // a sky image: a cloud frame skips the sky pass and its full-resolution image.
  LowRes lowRes = lowResAt(p, s, min(ground, frame.aerial.x));
  SkySides sides = skyRadianceSides(atmosphere, frame, vec2(p) + 0.5);
  Vec3 behind = mix(sides.sky * (Vec3(1.0) - lowRes.flatK) + lowRes.flatE,
                    sides.ground * (Vec3(1.0) - lowRes.groundFlatK) + lowRes.groundFlatE, sides.groundShare);
  // Light shafts: the air in front of everything scatters less where the clouds shade it. The
  // removal comes from the aerial-perspective volume, whose in-scatter towards a low sun can
  // exceed what the coarser sky-view table put into the pixel; capped at kMaxShaftShare of the
  // pixel per channel, so it darkens without turning the hue (a channel clamped to zero).
  Vec3 color = cloud.rgb + behind * (1.0 - cloud.a);
  color -= min(lowRes.shafts, kMaxShaftShare * color);
  imageStore(outImage, p, vec4(color, 1.0));
}
