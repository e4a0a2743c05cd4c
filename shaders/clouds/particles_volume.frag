#version 460
#extension GL_GOOGLE_include_directive : require
// Volume-aware blending in rasterization order (VK_EXT_rasterization_order_attachment_access):
// each fragment reads its pixel's open layer and what is behind it from the attachments the
// previous particles wrote, merges itself in (lib/volume_blend.glsl) and writes them back.
#include "clouds/common.glsl"
#include "clouds/shading.glsl"
#include "lib/volume_blend.glsl"
#include "clouds/particle_varyings.glsl"
layout(input_attachment_index = 0, binding = CLOUD_BINDING_LAYER_EXTENT) uniform subpassInput inLayerExtent;
layout(input_attachment_index = 1, binding = CLOUD_BINDING_LAYER_RADIANCE) uniform subpassInput inLayerRadiance;
layout(input_attachment_index = 2, binding = CLOUD_BINDING_BEHIND) uniform subpassInput inBehind;
layout(location = 0) out vec4 outLayerExtent;    // front_m, back_m, tau, split_m
layout(location = 1) out vec4 outLayerRadiance;  // rgb, tauFront
layout(location = 2) out vec4 outBehind;         // rgb radiance, a transmittance

void main() {
  Vec3 dir = normalize(varyingViewPos);
  ParticleFragment f = shadeParticle(particleOfFragment(), dir, groundAlong(dir), lightOfFragment());
  if (!f.hit) discard;
  vec4 extent = subpassLoad(inLayerExtent);
  VolumeBlendState s;
  vec4 radiance = subpassLoad(inLayerRadiance);
  s.open = vbLayer2(extent.x, extent.y, extent.z, radiance.rgb, extent.w, radiance.a);
  s.behind = subpassLoad(inBehind);
  s = vbAdd(s, vbLayer(f.front_m, f.back_m, f.tau, f.color));
  outLayerExtent = vec4(s.open.front_m, s.open.back_m, s.open.tau, s.open.split_m);
  outLayerRadiance = vec4(s.open.radiance, s.open.tauFront);
  outBehind = s.behind;
}
