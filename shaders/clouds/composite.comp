#version 460
#extension GL_GOOGLE_include_directive : require
// Final image: the clouds (premultiplied, over) in front of the sky, which they hide.
#include "shared/cloud_bindings.h"
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = CLOUD_COMPOSITE_SKY, rgba32f) uniform readonly image2D skyImage;
layout(binding = CLOUD_COMPOSITE_CLOUDS, rgba16f) uniform readonly image2D cloudImage;
layout(binding = CLOUD_COMPOSITE_OUT, rgba32f) uniform writeonly image2D outImage;
void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 s = imageSize(outImage);
  if (p.x >= s.x || p.y >= s.y) return;
  vec4 sky = imageLoad(skyImage, p);
  vec4 cloud = imageLoad(cloudImage, p);
  imageStore(outImage, p, vec4(cloud.rgb + sky.rgb * (1.0 - cloud.a), 1.0));
}
