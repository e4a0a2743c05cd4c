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

// How far (metres) the ray origin + t sunDir goes towards the sun before it has left a
// particle's unit sphere cut flat at y = cut (0 when it is not in it and does not meet it
// further on), with origin and sunDir in its unit-sphere frame (sunDir per metre). A texel's
// depth holds the particle's own optical depth too, whose shadow is already in its LUTs: the
// shading reads each texel past the particle's own chord on that texel's ray rather than
// subtracting the chord's depth, as the knots' interpolation error on a depth of 20 would be
// left over from the subtraction (a line of shadow wherever another particle's surface crosses).
// Needs lib/silhouette.glsl (cutSphereChord).
CUMULUS_FN Real sunDepthPastOwn_m(Vec3 origin, Vec3 sunDir, Real cut) {
  CutSphereChord c = cutSphereChord(origin, sunDir, cut);
  if (c.rho2 >= 1.0 || c.levelBelow || c.t1 <= c.t0) return 0.0;
  return max(c.t1, 0.0);
}
