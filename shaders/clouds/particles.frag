#version 460
#extension GL_GOOGLE_include_directive : require
// Per pixel and particle: the view ray against the ellipsoid (cut flat at the cloud base),
// optical depth from the reference particle's LUT, single scattering (LUT x phase) plus
// multiple scattering (LUT) in sunlight, an ambient skylight term, then the air in front.
// Output premultiplied (radiance, opacity), blended back to front.
#include "clouds/common.glsl"
layout(location = 0) in vec3 inViewPos;
layout(location = 1) flat in uint inParticle;
layout(location = 2) flat in vec4 inSunLight;
layout(location = 3) flat in vec3 inAmbient;
layout(location = 4) flat in vec3 inAerialTransmittance;
layout(location = 5) flat in vec3 inAerialInscatter;
layout(location = 0) out vec4 outColor;

void main() {
  CloudParticle p = particles[inParticle];
  Vec3 dir = normalize(inViewPos);  // the camera is at the origin of the camera-relative frame
  // Into the particle's unit-sphere frame: rows are the axes divided by the radii.
  Vec3 rel = -p.centre_m.xyz;
  Vec3 q = Vec3(dot(rel, p.axisX.xyz) / p.axisX.w, dot(rel, p.axisY.xyz) / p.axisY.w, dot(rel, p.axisZ.xyz) / p.axisZ.w);
  Vec3 dq = Vec3(dot(dir, p.axisX.xyz) / p.axisX.w, dot(dir, p.axisY.xyz) / p.axisY.w, dot(dir, p.axisZ.xyz) / p.axisZ.w);
  // |q + t dq| = 1 with t in metres along the world ray.
  Real a = dot(dq, dq), b = dot(q, dq), c = dot(q, q) - 1.0;
  Real disc = b * b - a * c;
  if (disc <= 0.0) discard;
  Real sq = sqrt(disc);
  Real t0 = (-b - sq) / a, t1 = (-b + sq) / a;
  t0 = max(t0, 0.0);  // the camera may be inside the particle
  // Flat base: keep the part of the chord above the cut plane y = extra.y of the unit sphere.
  Real cut = p.extra.y;
  if (abs(dq.y) > 1e-9) {
    Real tc = (cut - q.y) / dq.y;
    if (dq.y > 0.0) t0 = max(t0, tc); else t1 = min(t1, tc);
  } else if (q.y < cut) {
    discard;
  }
  if (t1 <= t0) discard;
  Vec3 entry = normalize(q + dq * t0);
  Vec3 localDir = normalize(dq);
  // Optical depth: the LUT's mean density along the chord (at the particle's rotation), times
  // the particle's extinction and the world length of the (cut) chord.
  Vec4 unit = odRotateUnit(odUnitFromAngles(odAnglesFromRay(entry, localDir)), p.extra.x);
  Real density = sampleOpticalDepth(unit, IVec4(cloudFrame.odSize)).x;
  Real sigma = p.centre_m.w;
  Real opacity = 1.0 - exp(-sigma * density * (t1 - t0));
  if (opacity < 1e-4) discard;
  // Scattering: the homogeneous-sphere LUTs at the particle's optical radius.
  Vec3 sunLocal = normalize(Vec3(dot(cloudFrame.toSun.xyz, p.axisX.xyz) / p.axisX.w,
                                 dot(cloudFrame.toSun.xyz, p.axisY.xyz) / p.axisY.w,
                                 dot(cloudFrame.toSun.xyz, p.axisZ.xyz) / p.axisZ.w));
  Real meanRadius = (p.axisX.w + p.axisY.w + p.axisZ.w) / 3.0;
  Real level = scatLevel(sigma * max(density, 0.05) * meanRadius, cloudFrame.lut.x);
  Vec2 s = sampleScattering(scatUnitFromRay(entry, localDir, sunLocal), level, IVec4(cloudFrame.scatSize));
  Real phase = henyeyGreenstein(cloudFrame.toSun.w, dot(cloudFrame.toSun.xyz, dir));
  // Sunlight: single scattering is shadowed by the occluders between the particle and the sun;
  // multiple scattering sees occlusion^(1/4): light that scattered on its way diffuses around
  // and through the occluders, which the per-particle LUT cannot know (heuristic; without it a
  // particle under another is black).
  Real occlusion = inSunLight.a;
  Vec3 radiance = inSunLight.rgb * (s.x * phase * occlusion + s.y * sqrt(sqrt(occlusion)));
  // Ambient light scattered by the particle: an opaque non-absorbing particle in an isotropic
  // field of radiance L sends L back (heuristic scale in lut.y).
  radiance += inAmbient * (cloudFrame.lut.y * opacity);
  // The air between the particle and the camera.
  Vec3 color = radiance * inAerialTransmittance + inAerialInscatter * opacity;
  outColor = vec4(color, opacity);
}
