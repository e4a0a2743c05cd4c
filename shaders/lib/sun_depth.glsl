// The sun depth map: per texel of a light-space grid (rays along the sun, as the shafts' shadow
// map), the optical depth tau(s) of all the particles between the sun and the point at
// coordinate s along the ray (towards the sun, camera-relative metres). The particle shading
// reads it per pixel, so the sunlight can change across a particle: bright where the pixel's
// point lies near its cloud's sunlit surface (the silver lining of a back-lit cloud, the lit
// side of a wide one), dark deeper in, where the per-particle light occlusion gives one value
// for the whole particle. Built on the CPU (renderer/clouds/shadow.cpp); shared by the GPU and
// the CPU (see shared/prelude.h).
//
// tau(s) is stored as the places s_0, s_1, s_2 where it reaches sunDepthKnotTau(k) = 0.05, 1 and 3
// (s_0 >= s_1 >= s_2), and the column's whole depth: read linearly between
// them, the last segment extended below s_2, and never more than the whole. Through homogeneous
// ellipsoids tau(s) is piecewise linear, exactly so between two knots when no chord starts or
// ends between them: one particle's column is read exactly, above, inside and below it. Past
// tau 3 the direct sunlight is under e^-3 = 5 % of the sun's and the extension reads it only
// roughly. A column whose depth stays under a knot places the knots it does not reach on the line
// through the last knot reached and the column's bottom, so that the depth is exact down to the
// bottom and flat below it. A texel no particle crosses has its knots at -SUN_DEPTH_EMPTY and a
// whole depth of 0.
const Real SUN_DEPTH_EMPTY = 1.0e30;
// The column's top s_0 is where tau reaches this rather than where the first chord starts: the
// grazing tip of a particle high above would otherwise start the reading there, and the air
// between it and the cloud below read as shadowed (e^-0.85 instead of 1, found by
// SunDepthMap.MatchesTheParticlesOpticalDepthOverACloudField). Above s_0 the reading is 0, at
// most 5 % too much sunlight.
const Real SUN_DEPTH_TOP_TAU = 0.05;

CUMULUS_FN Real sunDepthKnotTau(int k) { return k == 0 ? SUN_DEPTH_TOP_TAU : (k == 1 ? 1.0 : 3.0); }

// tau at coordinate s of a texel (s_0, s_1, s_2, whole depth).
CUMULUS_FN Real sunDepthTau(Vec4 texel, Real s) {
  if (s >= texel.x) return 0.0;
  Real tau;
  if (s >= texel.y) {
    tau = sunDepthKnotTau(0) + (sunDepthKnotTau(1) - sunDepthKnotTau(0)) * (texel.x - s) / max(texel.x - texel.y, 1e-6);
  } else {
    tau = sunDepthKnotTau(1) + (sunDepthKnotTau(2) - sunDepthKnotTau(1)) * (texel.y - s) / max(texel.y - texel.z, 1e-6);
  }
  return min(tau, texel.w);
}

// ---- reading the map per pixel: the includer provides Vec4 fetchSunDepth(IVec2 texel) and
// defines SUN_DEPTH_HAS_MAP before including (the particle shaders read the storage image, the
// CPU tests a SunDepthMap).
// An upper bound on tau at coordinate `at` of a texel's ray, from its knots below `at` and its
// whole depth (at the bottom): the depth there less the particle's own extinction `ownSigma`
// over the part of its own chord [ownLow, ownHigh] between (the particle's own medium is at
// least that dense there). Where a knot lies inside the particle below a gap (a cloud above,
// clear air, then the particle's top), the linear reading spans the gap and reads the top as
// deep as the knot; the bound reads it as the cloud above (exactly, when the particle is the
// lowest in the column: the whole depth less its own chord).
CUMULUS_FN Real sunDepthBoundAbove(Vec4 texel, Real at, Real ownLow, Real ownHigh, Real ownSigma) {
  Real bound = texel.w - ownSigma * max(min(at, ownHigh) - ownLow, 0.0);
  if (texel.y < at) bound = min(bound, sunDepthKnotTau(1) - ownSigma * max(min(at, ownHigh) - max(texel.y, ownLow), 0.0));
  if (texel.z < at) bound = min(bound, sunDepthKnotTau(2) - ownSigma * max(min(at, ownHigh) - max(texel.z, ownLow), 0.0));
  return max(bound, 0.0);
}

#ifdef SUN_DEPTH_HAS_MAP
// The map's frame, as CloudFrameParams holds it: unit toSun, the light-space axes (shadowAxisU,
// shadowAxisV) and `map` = (u, v) of its corner (m, camera-relative), texel size (m), texels per
// side (0: no map).
struct SunDepthFrame {
  Vec3 toSun;
  Vec3 axisU;
  Vec3 axisV;
  Vec4 map;
};

// The share of the direct sunlight that the other particles let reach `point` (camera-relative
// metres) of a particle (centre, unit axes, their radii, flat-base cut in unit-sphere y): the
// four texels around it, each read past the particle's own chord on its ray and no deeper than
// sunDepthBoundAbove allows (`ownSigma`: its extinction x the mean chord density, as the map
// takes it), their transmittances interpolated bilinearly. Outside the map, and over its outer
// tenth as a cross-fade, `perParticle` (the particle's light-occlusion value) is used. A texel's
// depth holds the particle's own too, whose shadow is already in its LUTs: reading past its chord
// rather than subtracting the chord's depth keeps the knots' interpolation error on a depth of
// 20 out (subtracted, it drew a line of shadow wherever another particle's surface crossed).
// Needs lib/silhouette.glsl (cutSphereChord).
CUMULUS_FN Real sunDepthTransmittance(SunDepthFrame f, Vec3 centre, Vec3 axisX, Vec3 axisY, Vec3 axisZ, Vec3 radii, Real cut,
                                      Real ownSigma, Vec3 point, Real perParticle) {
  Vec4 map = f.map;
  if (map.w < 0.5) return perParticle;
  Vec2 texel = (Vec2(dot(point, f.axisU), dot(point, f.axisV)) - Vec2(map.x, map.y)) / map.z - 0.5;  // in texel centres
  Real n = map.w;
  Real inside = smoothstep(0.0, 0.1 * n, min(min(texel.x, texel.y), min(n - 1.0 - texel.x, n - 1.0 - texel.y)));
  if (inside <= 0.0) return perParticle;
  Real s = dot(point, f.toSun);
  Vec2 base = floor(texel);
  Vec2 frac = texel - base;
  Vec3 sunQ = Vec3(dot(f.toSun, axisX) / radii.x, dot(f.toSun, axisY) / radii.y, dot(f.toSun, axisZ) / radii.z);
  Real sum = 0.0;
  for (int k = 0; k < 4; ++k) {
    Vec2 corner = Vec2(Real(k & 1), Real(k >> 1));
    Vec2 at = base + corner;
    Vec2 uv = Vec2(map.x, map.y) + (at + 0.5) * map.z;
    Vec3 rel = f.axisU * uv.x + f.axisV * uv.y + f.toSun * s - centre;
    Vec3 q = Vec3(dot(rel, axisX) / radii.x, dot(rel, axisY) / radii.y, dot(rel, axisZ) / radii.z);
    CutSphereChord own = cutSphereChord(q, sunQ, cut);
    Vec4 texelDepth = fetchSunDepth(IVec2(at));
    Real tau;
    if (own.rho2 < 1.0 && !own.levelBelow && own.t1 > own.t0) {
      Real past = s + max(own.t1, 0.0);
      tau = min(sunDepthTau(texelDepth, past), sunDepthBoundAbove(texelDepth, past, s + own.t0, s + own.t1, ownSigma));
    } else {
      tau = sunDepthTau(texelDepth, s);
    }
    Vec2 w = mix(Vec2(1.0) - frac, frac, corner);
    sum += w.x * w.y * exp(-tau);
  }
  return mix(perParticle, sum, inside);
}
#endif
