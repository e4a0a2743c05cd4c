#version 460
#extension GL_GOOGLE_include_directive : require
// Each particle is drawn as a polygon around its silhouette (silhouettePolygonVertex in
// lib/particle.glsl), or as a rectangle over the whole view when the camera is near or inside it
// (nearProxyClip; PROXY_VERTICES vertices from gl_VertexIndex, no vertex buffers); the particle and its light
// (clouds/light.comp) are passed on flat (clouds/particle_varyings.glsl). Instance i draws the i-th
// particle in view (clouds/cull.comp), so the instance order is still back to front.
#include "clouds/common.glsl"
#define CLOUD_PARTICLE_VERTEX
#include "clouds/particle_varyings.glsl"
layout(std430, binding = CLOUD_BINDING_PARTICLE_LIGHT) readonly buffer Lights { CloudParticleLight lights[]; };
layout(std430, binding = CLOUD_BINDING_VISIBLE) readonly buffer Visible { uint visible[]; };
void main() {
  uint index = visible[gl_InstanceIndex];
  CloudParticle p = particles[index];
  Vec4 polygon = silhouettePolygonVertex(p.centre_m.xyz, p.axisX.xyz * p.axisX.w, p.axisY.xyz * p.axisY.w,
                                         p.axisZ.xyz * p.axisZ.w, gl_VertexIndex);
  mat4 clipFromView = mat4(cloudFrame.clipFromView0, cloudFrame.clipFromView1, cloudFrame.clipFromView2, cloudFrame.clipFromView3);
  if (polygon.w != 0.0) {
    varyingViewPos = polygon.xyz;
    gl_Position = clipFromView * vec4(polygon.xyz, 1.0);
  } else {
    // Near or inside: the whole view, a little beyond its edges (clipping cuts that away). Within
    // 1.25 radii a particle spans over 100 degrees, so its box's projection left little of a view
    // uncovered. The fragment's ray is the view's through the point of the screen (affine across
    // it, and w = 1 at every corner, so interpolated exactly).
    Vec2 corner = nearProxyClip(Vec2(-1.01), Vec2(1.01), gl_VertexIndex);
    // Clip y runs down the image (renderer/core/renderer.cpp flips it), the frame's up.
    varyingViewPos = viewRayAtNdc(frame, Vec2(corner.x, -corner.y));
    gl_Position = vec4(corner, 0.5, 1.0);
  }
  varyingIndex = index;
  CloudParticleLight light = lights[index];
  varyingLight = vec4[5](light.sun, light.ambient, light.aerialTransmittance, light.aerialInscatter, light.scattering);
  varyingParticle = vec4[6](p.centre_m, p.axisX, p.axisY, p.axisZ, p.extra, p.column);
}
