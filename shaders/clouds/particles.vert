#version 460
#extension GL_GOOGLE_include_directive : require
// Each particle is drawn as a polygon around its silhouette (silhouettePolygonVertex in
// lib/particle.glsl), or as its oriented bounding box when the camera is near or inside it
// (PROXY_VERTICES vertices from gl_VertexIndex, no vertex buffers); the particle and its light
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
  Vec3 pos = polygon.xyz;
  if (polygon.w == 0.0) {
    int corner = boxCorner(gl_VertexIndex);
    Vec3 c = Vec3((corner & 1) != 0 ? 1.0 : -1.0, (corner & 2) != 0 ? 1.0 : -1.0, (corner & 4) != 0 ? 1.0 : -1.0);
    pos = p.centre_m.xyz + p.axisX.xyz * (c.x * p.axisX.w) + p.axisY.xyz * (c.y * p.axisY.w) + p.axisZ.xyz * (c.z * p.axisZ.w);
  }
  varyingViewPos = pos;
  varyingIndex = index;
  mat4 clipFromView = mat4(cloudFrame.clipFromView0, cloudFrame.clipFromView1, cloudFrame.clipFromView2, cloudFrame.clipFromView3);
  gl_Position = clipFromView * vec4(pos, 1.0);
  CloudParticleLight light = lights[index];
  varyingLight = vec4[5](light.sun, light.ambient, light.aerialTransmittance, light.aerialInscatter, light.scattering);
  varyingParticle = vec4[6](p.centre_m, p.axisX, p.axisY, p.axisZ, p.extra, p.column);
}
