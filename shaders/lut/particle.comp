#version 460
#extension GL_GOOGLE_include_directive : require
// One homogeneous reference particle (a sphere) lit by a directional sun of irradiance 1,
// shaded exactly as the cloud frame shades particles: ray-sphere intersection, then the
// scattering LUTs (single scattering times the sun's phase, plus multiple scattering).
// Output per pixel: (total, single, multiple, opacity); radiance per unit sun irradiance.
#include "lut/common.glsl"
layout(local_size_x = CLOUD_LOCAL_SIZE, local_size_y = CLOUD_LOCAL_SIZE) in;
layout(std140, binding = CLOUD_BINDING_PARAMS) uniform Params { ParticleRenderParams params; };
layout(binding = CLOUD_BINDING_OUTPUT, rgba32f) uniform writeonly image2D outImage;

Real sunPhase(Real cosTheta) {
  return params.medium.z > 0.5 ? cornetteShanks(params.medium.y, cosTheta) : henyeyGreenstein(params.medium.y, cosTheta);
}

void main() {
  IVec2 size = imageSize(outImage);
  IVec2 px = IVec2(gl_GlobalInvocationID.xy);
  if (px.x >= size.x || px.y >= size.y) return;
  // Pixel centre, row 0 at the top: ndc in [-1, 1], +y up.
  Vec2 ndc = Vec2(2.0 * (Real(px.x) + 0.5) / Real(size.x) - 1.0, 1.0 - 2.0 * (Real(px.y) + 0.5) / Real(size.y));
  Vec3 origin = params.cameraPosition_m.xyz;
  Vec3 dir = params.cameraForward.xyz;
  if (params.cameraPosition_m.w > 0.5) {
    dir = normalize(params.cameraForward.xyz + params.cameraRight.xyz * (ndc.x * params.projection.x) +
                    params.cameraUp.xyz * (ndc.y * params.projection.y));
  } else {
    origin += params.cameraRight.xyz * (ndc.x * params.projection.x) + params.cameraUp.xyz * (ndc.y * params.projection.y);
  }
  Real radius = params.sphere.w;
  Vec2 hit = raySphere(origin - params.sphere.xyz, dir, radius);
  if (hit.x > hit.y || hit.y <= 0.0) {
    imageStore(outImage, px, vec4(0.0));
    return;
  }
  Real tEnter = max(hit.x, 0.0);
  Vec3 start = normalize((origin + dir * tEnter - params.sphere.xyz) / radius);
  Real opticalRadius = params.medium.x * radius;
  IVec4 n = IVec4(params.scatSize);
  Vec3 unit = scatUnitFromRay(start, dir, params.toSun.xyz);
  Vec2 s = sampleScattering(unit, scatLevel(opticalRadius, params.medium.w), n);
  Real single = s.x * sunPhase(dot(params.toSun.xyz, dir));
  Real multiple = s.y;
  Real opacity = 1.0 - exp(-params.medium.x * (hit.y - tEnter));
  imageStore(outImage, px, vec4(single + multiple, single, multiple, opacity));
}
