#version 460
#extension GL_GOOGLE_include_directive : require
// Volume-aware blending's last step: the open layer of each pixel in front of what is behind
// it, as premultiplied (radiance, opacity) like the plain blending mode's target.
#include "shared/prelude.h"
#include "shared/cloud_bindings.h"
#include "lib/volume_blend.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = CLOUD_RESOLVE_EXTENT, rgba32f) uniform readonly image2D layerExtent;
layout(binding = CLOUD_RESOLVE_RADIANCE, rgba32f) uniform readonly image2D layerRadiance;
layout(binding = CLOUD_RESOLVE_BEHIND, rgba32f) uniform readonly image2D behind;
layout(binding = CLOUD_RESOLVE_OUT, rgba16f) uniform writeonly image2D cloudImage;
layout(binding = CLOUD_RESOLVE_DEPTH, r32f) uniform writeonly image2D cloudDepth;
void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 s = imageSize(cloudImage);
  if (p.x >= s.x || p.y >= s.y) return;
  vec4 e = imageLoad(layerExtent, p);
  VolumeBlendState st;
  st.open = vbLayer(e.x, e.y, e.z, imageLoad(layerRadiance, p).rgb);
  st.behind = imageLoad(behind, p);
  vec4 r = vbResolve(st);
  imageStore(cloudImage, p, vec4(r.rgb, 1.0 - r.a));
  // The open layer is the nearest (particles arrive back to front); none: nothing in front.
  imageStore(cloudDepth, p, vec4(st.open.tau > 0.0 ? st.open.front_m : 3.0e38));
}
