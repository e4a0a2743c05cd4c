#version 460
#extension GL_GOOGLE_include_directive : require
// Final image: the clouds (premultiplied, over) in front of the sky, which they hide. The
// clouds may have been drawn at a lower resolution: each output pixel takes the bilinear
// footprint of the four nearest cloud texels, and a texel whose nearest cloud lies beyond this
// pixel's ground (depth-aware: the planet is the scene's only opaque surface) adds nothing
// there, so clouds do not bleed over the horizon of the ground seen from above. Premultiplied
// values interpolate without dark or bright fringes.
#include "shared/prelude.h"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"
#include "shared/cloud_bindings.h"
#include "lib/atmosphere.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = CLOUD_COMPOSITE_SKY, rgba32f) uniform readonly image2D skyImage;
layout(binding = CLOUD_COMPOSITE_CLOUDS, rgba16f) uniform readonly image2D cloudImage;
layout(binding = CLOUD_COMPOSITE_DEPTH, r32f) uniform readonly image2D cloudDepth;
layout(binding = CLOUD_COMPOSITE_OUT, rgba32f) uniform writeonly image2D outImage;
layout(std140, binding = CLOUD_COMPOSITE_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_COMPOSITE_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(push_constant) uniform Push { uint hasDepth; } push;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 s = imageSize(outImage);
  if (p.x >= s.x || p.y >= s.y) return;
  ivec2 low = imageSize(cloudImage);
  vec4 cloud;
  if (low == s) {
    cloud = imageLoad(cloudImage, p);
  } else {
    Real ground = distanceToGround(atmosphere, frame.cameraPosition_m.xyz, viewDirection(frame, vec2(p) + 0.5));
    if (ground < 0.0) ground = 3.0e38;
    vec2 t = (vec2(p) + 0.5) / vec2(s) * vec2(low) - 0.5;
    ivec2 i0 = ivec2(floor(t));
    vec2 f = t - vec2(i0);
    cloud = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
      ivec2 o = ivec2(k & 1, k >> 1);
      ivec2 q = clamp(i0 + o, ivec2(0), low - 1);
      float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
      bool visible = push.hasDepth == 0u || imageLoad(cloudDepth, q).x < ground;
      if (visible) cloud += w * imageLoad(cloudImage, q);
    }
  }
  vec4 sky = imageLoad(skyImage, p);
  imageStore(outImage, p, vec4(cloud.rgb + sky.rgb * (1.0 - cloud.a), 1.0));
}
