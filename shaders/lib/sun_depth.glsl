// The sun depth map: per texel of a light-space grid (rays along the sun, as the shafts' shadow
// map), the optical depth tau(s) of all the particles between the sun and the point at
// coordinate s along the ray (towards the sun, camera-relative metres). The particle shading
// reads it across each particle (a grid of readings per particle, interpolated per pixel), so the
// sunlight can change across a particle: bright where the pixel's point lies near its cloud's
// sunlit surface (the silver lining of a back-lit cloud, the lit
// side of a wide one), dark deeper in, where the per-particle light occlusion gives one value
// for the whole particle. Built on the CPU (renderer/clouds/shadow.cpp); shared by the GPU and
// the CPU (see shared/prelude.h).
//
// tau(s) is stored as the places s_0 .. s_5 where it reaches sunDepthKnotTau(k) = 0.05, 1, 3, 8,
// 20 and 50 (s_0 >= s_1 >= ...), the column's whole depth and its bottom (where its lowest chord
// ends), in two texels: the upper (s_0, s_1, s_2, whole depth) in the map's first half of rows and
// the lower (s_3, s_4, s_5, bottom) in the second (SunDepthTexel, renderer/clouds/shadow.hpp). It is read linearly between
// the knots, from the last knot to the whole depth at the bottom, and never more than the whole.
// Through homogeneous ellipsoids tau(s) is piecewise linear, exactly so between two knots when no
// chord starts or ends between them: one particle's column is read exactly, above, inside and
// below it. The deep knots are for the light diffusing through the cloud, which takes the depth
// towards the sun and away from it at the pixel's point (lib/diffusion.glsl): with knots to 3 only,
// the depth deeper in was the last segment's extension, 10 % off on average over a cloud field and
// under half of it in the bodies of back-lit clouds, and the depth away from the sun (the whole
// less that) as much too deep, which let the slab reflect light back towards the camera from the
// side the sun had not reached (together with the overlap below, the bodies' excess over the
// Monte Carlo reference, cumulus reference, halved). A column whose depth stays
// under a knot places the knots it does not reach on the line through the last knot reached and
// the column's bottom, so that the depth is exact down to the bottom and flat below it. A texel no
// particle crosses has its knots and bottom at -SUN_DEPTH_EMPTY and a whole depth of 0.
const Real SUN_DEPTH_EMPTY = 1.0e30;
// The column's top s_0 is where tau reaches this rather than where the first chord starts: the
// grazing tip of a particle high above would otherwise start the reading there, and the air
// between it and the cloud below read as shadowed (e^-0.85 instead of 1, found by
// SunDepthMap.MatchesTheParticlesOpticalDepthOverACloudField). Above s_0 the reading is 0, at
// most 5 % too much sunlight.
const Real SUN_DEPTH_TOP_TAU = 0.05;
const int SUN_DEPTH_KNOTS = 6;

CUMULUS_FN Real sunDepthKnotTau(int k) {
  return k == 0 ? SUN_DEPTH_TOP_TAU : (k == 1 ? 1.0 : (k == 2 ? 3.0 : (k == 3 ? 8.0 : (k == 4 ? 20.0 : 50.0))));
}

// Knot k's coordinate of a texel (upper, lower halves).
CUMULUS_FN Real sunDepthKnot(Vec4 upper, Vec4 lower, int k) { return k < 3 ? upper[k] : lower[k - 3]; }

// tau at coordinate s of a texel.
CUMULUS_FN Real sunDepthTau(Vec4 upper, Vec4 lower, Real s) {
  if (s >= upper.x) return 0.0;
  Real high = upper.x;
  Real tauHigh = sunDepthKnotTau(0);
  for (int k = 1; k < SUN_DEPTH_KNOTS; ++k) {
    Real low = sunDepthKnot(upper, lower, k);
    if (s >= low) return min(tauHigh + (sunDepthKnotTau(k) - tauHigh) * (high - s) / max(high - low, 1e-6), upper.w);
    high = low;
    tauHigh = sunDepthKnotTau(k);
  }
  // Below the last knot: on to the whole depth at the bottom (a column under the last knot's depth
  // has placed it below its bottom, and s is below both).
  if (lower.w >= high) return upper.w;
  return min(tauHigh + (upper.w - tauHigh) * (high - s) / max(high - lower.w, 1e-6), upper.w);
}

// What the shading takes from a reading r (the light of sunDepthReadAll; clouds/common.glsl stores it per grid node):
// (direct sunlight, the other particles' depth towards the sun, away from it), the map's where
// it holds the point (r.w) and otherwise the particle's own light-occlusion values.
CUMULUS_FN Vec3 sunDepthLight(Vec4 r, Real perParticleDirect, Real perParticleToward, Real perParticleAway) {
  return mix(Vec3(perParticleDirect, perParticleToward, perParticleAway), Vec3(r.x, min(r.y, r.z), max(r.z - r.y, 0.0)), r.w);
}

// What a particle's grid node holds (clouds/common.glsl, writeSunGrid): its reading taken as the
// shading takes it (sunDepthLight, mixed with the particle's own light-occlusion values where the
// map fades out), as (direct sunlight, the other particles' depth towards the sun, their whole
// column, their overlap inside the particle's chord x the map's weight). One vec4 per node: the
// fragments' four loads of two vec4s each cost ~20 ms of the particle pass at 1280 x 720.
CUMULUS_FN Vec4 sunGridNodeValue(Vec4 light, Real overlap, Real perParticleDirect, Real perParticleToward, Real perParticleAway) {
  Vec3 l = sunDepthLight(light, perParticleDirect, perParticleToward, perParticleAway);
  return Vec4(l.x, l.y, l.y + l.z, overlap * light.w);
}

// The light at a pixel's point from the grid's interpolated node value: the overlap's share
// `towardShare` (the part of the particle's chord along the sun between the point and the exit)
// shades the direct light and counts towards the sun, within the whole column. Returns (direct
// sunlight, the others' depth towards the sun, away from it), as sunDepthLight.
CUMULUS_FN Vec3 sunGridNodeLight(Vec4 node, Real towardShare) {
  Real between = node.w * towardShare;
  return Vec3(node.x * exp(-between), min(node.y + between, node.z), max(node.z - node.y - between, 0.0));
}

// ---- a grid of readings per particle
// The particle shading does not read the map per pixel: each particle reads it at a grid of
// CLOUD_SUN_GRID x CLOUD_SUN_GRID nodes across its shadow (clouds/light.comp, once per frame),
// each where the sun's ray through the node leaves it, and a pixel interpolates the four nodes
// around its point. The reading's four texels, chord solves and knot arithmetic per fragment
// cost ~15 % of the particle pass; the grid's nodes are ~1/3 of a particle's width apart, which
// keeps the light's change across a particle (its lit and shaded sides) and leaves out what is
// finer (the map's 64 m texels are finer than the nodes for every particle; it shows on the
// nearest).
// (needs shared/cloud_bindings.h)

// A vector's components along a particle's unit axes, each times `scale` (1 / the radii: the
// particle's unit-sphere frame; the radii: its support along the vector).
CUMULUS_FN Vec3 sunDepthAlongAxes(Vec3 v, Vec3 axisX, Vec3 axisY, Vec3 axisZ, Vec3 scale) {
  return Vec3(dot(v, axisX), dot(v, axisY), dot(v, axisZ)) * scale;
}

// The particle's extent along the map's axes u and v: its shadow's bounding box half-widths.
CUMULUS_FN Vec2 sunGridExtent(Vec3 axisU, Vec3 axisV, Vec3 axisX, Vec3 axisY, Vec3 axisZ, Vec3 radii) {
  return Vec2(length(sunDepthAlongAxes(axisU, axisX, axisY, axisZ, radii)), length(sunDepthAlongAxes(axisV, axisX, axisY, axisZ, radii)));
}

// The grid spans this share of the particle's extent, so that its corners lie on the outline of a
// round particle's shadow: nodes outside the shadow would read the light beside the particle.
const Real SUN_GRID_SPAN = 0.7071;

// Node (i, j) of the particle's grid (i along u, j along v, over SUN_GRID_SPAN of its extent): the
// camera-relative point where the sun's ray through the node leaves the particle's cut solid. A
// node whose ray would miss the particle (a corner of an elongated shadow) is pulled towards the
// centre until its ray passes just inside the outline (at 0.99 of the radius), and further where
// the flat base cuts its chord away.
CUMULUS_FN Vec3 sunGridNode(Vec3 toSun, Vec3 axisU, Vec3 axisV, Vec3 centre, Vec3 axisX, Vec3 axisY, Vec3 axisZ, Vec3 radii, Real cut,
                            int i, int j) {
  Vec2 extent = sunGridExtent(axisU, axisV, axisX, axisY, axisZ, radii);
  Vec2 offset = (Vec2(Real(i), Real(j)) * (2.0 / Real(CLOUD_SUN_GRID - 1)) - 1.0) * extent * SUN_GRID_SPAN;
  Vec3 rel = axisU * offset.x + axisV * offset.y;  // from the centre, on the plane through it across the sun
  Vec3 inverseRadii = Vec3(1.0) / radii;
  Vec3 q = sunDepthAlongAxes(rel, axisX, axisY, axisZ, inverseRadii);
  Vec3 sunQ = sunDepthAlongAxes(toSun, axisX, axisY, axisZ, inverseRadii);
  CutSphereChord c = cutSphereChord(q, sunQ, cut);
  // The closest approach scales with the offset (the rays are parallel, through the centre's plane).
  if (c.rho2 > 0.98) {
    Real pull = sqrt(0.98 / c.rho2);
    rel = rel * pull;
    q = q * pull;
    c = cutSphereChord(q, sunQ, cut);
  }
  // A ray the flat base takes the whole chord of (under it, for a low sun) is pulled further in,
  // halving its offset until it meets the solid (the middle ray always does while the centre is
  // above the base).
  for (int k = 0; k < 6 && (c.levelBelow || c.t1 <= c.t0); ++k) {
    rel = rel * 0.5;
    q = q * 0.5;
    c = cutSphereChord(q, sunQ, cut);
  }
  Real t = c.rho2 < 1.0 ? c.t1 : c.tMid;
  return centre + rel + toSun * t;
}

// The grid coordinates (in nodes, 0 .. CLOUD_SUN_GRID - 1) of a camera-relative point of the
// particle, clamped to the grid.
CUMULUS_FN Vec2 sunGridCoordinates(Vec3 point, Vec3 centre, Vec3 axisU, Vec3 axisV, Vec2 extent) {
  Vec3 rel = point - centre;
  Vec2 d = Vec2(dot(rel, axisU), dot(rel, axisV)) / max(extent * SUN_GRID_SPAN, Vec2(1e-6));
  return clamp((d + 1.0) * 0.5, 0.0, 1.0) * Real(CLOUD_SUN_GRID - 1);
}

// The grid cell (its lower node) holding grid coordinates g.
CUMULUS_FN IVec2 sunGridCell(Vec2 g) { return IVec2(clamp(floor(g), Vec2(0.0), Vec2(Real(CLOUD_SUN_GRID - 2)))); }

// Where node (i, j) (along u, v) of particle `particle`'s grid lies in the grid image: each
// particle's nodes a CLOUD_SUN_GRID-texel square, CLOUD_SUN_GRID_TILES_PER_ROW squares per row of
// the image, in particle order (clouds/light.comp writes them, the shading reads the four around a
// point). An image rather than a buffer: the fragment shader reads four nodes at an index that
// differs from pixel to pixel, which lavapipe does one lane at a time from a storage buffer and
// as one gather per node from an image (the buffer's reads were ~1/5 of the particle pass).
CUMULUS_FN IVec2 sunGridNodeTexel(UInt particle, int i, int j) {
  return IVec2(int(particle % UInt(CLOUD_SUN_GRID_TILES_PER_ROW)) * CLOUD_SUN_GRID + i,
               int(particle / UInt(CLOUD_SUN_GRID_TILES_PER_ROW)) * CLOUD_SUN_GRID + j);
}

// The grid image's size (width, height) in texels for `particles` particles.
CUMULUS_FN IVec2 sunGridImageSize(UInt particles) {
  UInt rows = max((particles + UInt(CLOUD_SUN_GRID_TILES_PER_ROW - 1)) / UInt(CLOUD_SUN_GRID_TILES_PER_ROW), UInt(1));
  return IVec2(CLOUD_SUN_GRID_TILES_PER_ROW * CLOUD_SUN_GRID, int(rows) * CLOUD_SUN_GRID);
}

// The bilinear interpolation at grid coordinates g of the cell's nodes (lower u and v first).
CUMULUS_FN Vec4 sunGridInterpolate(Vec4 n00, Vec4 n10, Vec4 n01, Vec4 n11, Vec2 g) {
  Vec2 f = g - Vec2(sunGridCell(g));
  return mix(mix(n00, n10, f.x), mix(n01, n11, f.x), f.y);
}

// ---- reading the map at a point: the includer provides Vec4 fetchSunDepth(IVec2 texel), over
// an image holding one or more maps of size x 2 size texels each, one below the other (a map's
// upper halves in its rows 0 .. size - 1, its lower halves below, from its frame's first row), and
// defines SUN_DEPTH_HAS_MAP before including (clouds/light.comp reads the storage image, the CPU
// tests a SunDepthMap).
// An upper bound on tau at coordinate `at` of a texel's ray, from its knots below `at` and its
// whole depth (at the bottom): the depth there less the particle's own extinction `ownSigma`
// over the part of its own chord [ownLow, ownHigh] between (the particle's own medium is at
// least that dense there). Where a knot lies inside the particle below a gap (a cloud above,
// clear air, then the particle's top), the linear reading spans the gap and reads the top as
// deep as the knot; the bound reads it as the cloud above (exactly, when the particle is the
// lowest in the column: the whole depth less its own chord).
CUMULUS_FN Real sunDepthBoundAbove(Vec4 upper, Vec4 lower, Real at, Real ownLow, Real ownHigh, Real ownSigma) {
  Real bound = upper.w - ownSigma * max(min(at, ownHigh) - ownLow, 0.0);
  for (int k = 1; k < SUN_DEPTH_KNOTS; ++k) {
    Real knot = sunDepthKnot(upper, lower, k);
    if (knot < at) bound = min(bound, sunDepthKnotTau(k) - ownSigma * max(min(at, ownHigh) - max(knot, ownLow), 0.0));
  }
  return max(bound, 0.0);
}

#ifdef SUN_DEPTH_HAS_MAP
// A map's frame, as CloudFrameParams holds it: unit toSun, the light-space axes (shadowAxisU,
// shadowAxisV), `map` = (u, v) of its corner (m, camera-relative), texel size (m), texels per
// side (0: no map), and the image row its texels start at.
struct SunDepthFrame {
  Vec3 toSun;
  Vec3 axisU;
  Vec3 axisV;
  Vec4 map;
  int firstRow;
};

// The frame of map `level` (0: the near map, 1: the far one) in the image the renderer uploads
// (renderer/clouds/shadow.cpp, sunDepthImageTexels): `imageWidth` texels wide, the near map's
// 2 x imageWidth rows, then the far one's. `map` as SunDepthFrame's (CloudFrameParams sunDepth,
// sunDepthFar).
CUMULUS_FN SunDepthFrame sunDepthMapFrame(Vec3 toSun, Vec3 axisU, Vec3 axisV, Vec4 map, int level, int imageWidth) {
  SunDepthFrame f;
  f.toSun = toSun;
  f.axisU = axisU;
  f.axisV = axisV;
  f.map = map;
  f.firstRow = 2 * imageWidth * level;
  return f;
}

// What the other particles do to the sunlight at `point` (camera-relative metres) of a particle
// (centre, unit axes, their radii, flat-base cut in unit-sphere y, `ownSigma` its extinction x
// the mean chord density, as the map takes it), from the four texels around it:
//   x: the share of the direct sunlight they let through: each texel read past the particle's own
//      chord on its ray and no deeper than sunDepthBoundAbove allows, the transmittances
//      interpolated bilinearly;
//   y: their optical depth towards the sun from there (the same readings, interpolated in depth;
//      past tau 50 the line to the whole depth at the bottom). `point` is where a sun's ray
//      leaves the particle (a grid node's), so other particles overlapping the particle below
//      it count in z, not in y;
//   z: their whole column along the sun through there: each texel's whole depth less the
//      particle's own chord on its ray, both exact (the light diffusing through the cloud's
//      column, lib/diffusion.glsl, from the cloud rather than from the particle's neighbours);
//   w: how far the map holds the point: 1 inside, 0 beyond it, a cross-fade over its outer tenth
//      (where the caller mixes in the particle's own light-occlusion values).
// A texel's depth holds the particle's own too, whose shadow is already in its LUTs: reading
// past its chord rather than subtracting the chord's depth keeps the knots' interpolation error
// on a depth of 20 out (subtracted, it drew a line of shadow wherever another particle's surface
// crossed). Needs lib/silhouette.glsl (cutSphereChord).
// `overlap`: the other particles' optical depth inside the particle's own chord on the texels'
// rays (the depth across the chord less the particle's own), interpolated in depth. In a cloud
// the particles' stacked layers overlap by much of their size: between a pixel's point and where
// its sun ray leaves the particle, these neighbours shade it as the particle's own medium does,
// and the reading past the chord (y) leaves them out. The shading takes the part of it between its
// point and the exit (clouds/shading.glsl).
struct SunDepthReading {
  Vec4 light;  // x, y, z, w above
  Real overlap;
};
CUMULUS_FN SunDepthReading sunDepthReadAll(SunDepthFrame f, Vec3 centre, Vec3 axisX, Vec3 axisY, Vec3 axisZ, Vec3 radii, Real cut,
                                           Real ownSigma, Vec3 point) {
  Vec4 map = f.map;
  SunDepthReading reading;
  reading.light = Vec4(1.0, 0.0, 0.0, 0.0);
  reading.overlap = 0.0;
  if (map.w < 0.5) return reading;
  Vec2 texel = (Vec2(dot(point, f.axisU), dot(point, f.axisV)) - Vec2(map.x, map.y)) / map.z - 0.5;  // in texel centres
  Real n = map.w;
  Real inside = smoothstep(0.0, 0.1 * n, min(min(texel.x, texel.y), min(n - 1.0 - texel.x, n - 1.0 - texel.y)));
  if (inside <= 0.0) return reading;
  Real s = dot(point, f.toSun);
  Vec2 base = floor(texel);
  Vec2 frac = texel - base;
  // In the particle's unit-sphere frame: the sun, the first texel's ray at coordinate s, and the
  // steps to the next texel along u and v.
  Vec3 inverseRadii = Vec3(1.0) / radii;
  Vec3 sunQ = sunDepthAlongAxes(f.toSun, axisX, axisY, axisZ, inverseRadii);
  Vec2 uv0 = Vec2(map.x, map.y) + (base + 0.5) * map.z;
  Vec3 rel0 = f.axisU * uv0.x + f.axisV * uv0.y + f.toSun * s - centre;
  Vec3 q0 = sunDepthAlongAxes(rel0, axisX, axisY, axisZ, inverseRadii);
  Vec3 stepU = sunDepthAlongAxes(f.axisU, axisX, axisY, axisZ, inverseRadii * map.z);
  Vec3 stepV = sunDepthAlongAxes(f.axisV, axisX, axisY, axisZ, inverseRadii * map.z);
  Vec4 r = Vec4(0.0, 0.0, 0.0, inside);
  Real overlap = 0.0;
  for (int k = 0; k < 4; ++k) {
    Vec2 corner = Vec2(Real(k & 1), Real(k >> 1));
    Vec2 at = base + corner;
    CutSphereChord own = cutSphereChord(q0 + stepU * corner.x + stepV * corner.y, sunQ, cut);
    Vec4 texelDepth = fetchSunDepth(IVec2(at) + IVec2(0, f.firstRow));
    Vec4 texelDeep = fetchSunDepth(IVec2(at) + IVec2(0, f.firstRow + int(n)));
    Real tau;
    Real ownChord_m = 0.0;
    Real overlapHere = 0.0;
    if (own.rho2 < 1.0 && !own.levelBelow && own.t1 > own.t0) {
      Real past = s + max(own.t1, 0.0);
      tau = min(sunDepthTau(texelDepth, texelDeep, past), sunDepthBoundAbove(texelDepth, texelDeep, past, s + own.t0, s + own.t1, ownSigma));
      ownChord_m = own.t1 - own.t0;
      overlapHere = max(sunDepthTau(texelDepth, texelDeep, s + own.t0) - sunDepthTau(texelDepth, texelDeep, past) - ownSigma * (past - s - own.t0), 0.0);
    } else {
      tau = sunDepthTau(texelDepth, texelDeep, s);
    }
    Vec2 w = mix(Vec2(1.0) - frac, frac, corner);
    Real weight = w.x * w.y;
    r.x += weight * exp(-tau);
    r.y += weight * tau;
    r.z += weight * max(texelDepth.w - ownSigma * ownChord_m, 0.0);
    overlap += weight * overlapHere;
  }
  reading.light = r;
  reading.overlap = overlap;
  return reading;
}

// Two maps of the same texel count, the near one finer (renderer/clouds/shadow.hpp): the near
// map's reading where it holds the point, the far one's where the near one fades out over its
// outer tenth and beyond, and w = 0 (the particle's own light-occlusion values, sunDepthLight)
// only beyond both. The far map reaches past the particles' cut-off: without it, the particles
// beyond the near map's 8 km took their light from the light-occlusion walk at their centres,
// whose split of the column above and below the centre is not the point's: a wide layer seen
// from below, whose visible points lie low in its column, read 1.4 x too bright beyond ~6 km
// against the Monte Carlo reference (README, "Checking the light").
CUMULUS_FN SunDepthReading sunDepthCascade(SunDepthReading nearReading, SunDepthReading farReading) {
  Real wNear = nearReading.light.w;
  Real wFar = (1.0 - wNear) * farReading.light.w;
  Real w = wNear + wFar;
  if (w <= 0.0) return nearReading;
  SunDepthReading r;
  r.light = Vec4((Vec3(nearReading.light) * wNear + Vec3(farReading.light) * wFar) / w, w);
  r.overlap = (nearReading.overlap * wNear + farReading.overlap * wFar) / w;
  return r;
}

// The reading at `point` of a particle (as sunDepthReadAll) through a near map and a far one
// (sunDepthCascade): the far map is read only where the near one does not hold the point.
CUMULUS_FN SunDepthReading sunDepthReadCascade(SunDepthFrame nearFrame, SunDepthFrame farFrame, Vec3 centre, Vec3 axisX, Vec3 axisY,
                                               Vec3 axisZ, Vec3 radii, Real cut, Real ownSigma, Vec3 point) {
  SunDepthReading nearReading = sunDepthReadAll(nearFrame, centre, axisX, axisY, axisZ, radii, cut, ownSigma, point);
  if (nearReading.light.w >= 1.0) return nearReading;
  return sunDepthCascade(nearReading, sunDepthReadAll(farFrame, centre, axisX, axisY, axisZ, radii, cut, ownSigma, point));
}

#endif
