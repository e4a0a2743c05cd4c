// Reference-particle math shared by the GPU and the CPU (see shared/prelude.h for the rules).
//
// Particle frame: the unit sphere, +Y its local vertical (a particle's random rotation about
// it is an azimuth offset). The optical-depth LUT is indexed by a ray entering the sphere:
//   a: zenith of the start point from +Y, [0, pi]
//   b: azimuth of the start point about +Y, [0, 2 pi), periodic (atan(z, x))
//   c: angle between the ray and the inward normal, [0, pi / 2]
//   d: azimuth of the ray in the tangent frame (t1, t2) of the start point, [0, 2 pi), periodic
// with cell-centred texels: coordinate u in [0, 1) of axis n maps to texel u * n - 0.5.

const Real PARTICLE_PI = 3.14159265358979323846;

CUMULUS_FN Vec3 unitSphereDirection(Real zenith, Real azimuth) {
  Real s = sin(zenith);
  return Vec3(s * cos(azimuth), cos(zenith), s * sin(azimuth));
}

// Tangent frame at a point n of the sphere (n not at the poles): t1 along increasing azimuth,
// t2 = n x t1 along decreasing zenith... both unit, orthogonal to n.
CUMULUS_FN Vec3 tangentAzimuthal(Vec3 n) {
  Vec3 t = Vec3(-n.z, 0.0, n.x);
  Real l = length(t);
  return l > 1e-9 ? t / l : Vec3(1.0, 0.0, 0.0);
}

// The ray of an optical-depth LUT coordinate (a, b, c, d in radians). Returns the direction; the
// start point is unitSphereDirection(a, b).
CUMULUS_FN Vec3 odRayDirection(Real a, Real b, Real c, Real d) {
  Vec3 n = unitSphereDirection(a, b);
  Vec3 t1 = tangentAzimuthal(n);
  Vec3 t2 = cross(n, t1);
  return -n * cos(c) + (t1 * cos(d) + t2 * sin(d)) * sin(c);
}

// LUT angles of a ray entering the unit sphere at `p` (|p| = 1) along unit `dir`.
CUMULUS_FN Vec4 odAnglesFromRay(Vec3 p, Vec3 dir) {
  Real a = acos(clamp(p.y, -1.0, 1.0));
  Real b = atan(p.z, p.x);
  if (b < 0.0) b += 2.0 * PARTICLE_PI;
  Vec3 t1 = tangentAzimuthal(p);
  Vec3 t2 = cross(p, t1);
  Real c = acos(clamp(-dot(dir, p), 0.0, 1.0));
  Real d = atan(dot(dir, t2), dot(dir, t1));
  if (d < 0.0) d += 2.0 * PARTICLE_PI;
  return Vec4(a, b, c, d);
}

// Normalised [0, 1) coordinates of LUT angles.
CUMULUS_FN Vec4 odUnitFromAngles(Vec4 angles) {
  return Vec4(angles.x / PARTICLE_PI, angles.y / (2.0 * PARTICLE_PI), angles.z / (0.5 * PARTICLE_PI),
              angles.w / (2.0 * PARTICLE_PI));
}

// A particle turned by `rotation` radians about its local vertical +Y (turning +X towards +Z,
// the direction in which the start azimuth atan(z, x) grows) is looked up at the start azimuth
// minus the rotation; the tangent frame turns with the particle, so c and d are unchanged.
// `unit`: odUnitFromAngles coordinates of the ray in the particle's unturned frame; the result
// addresses the reference particle (OpticalDepth.RotationAboutTheVerticalIsAnAzimuthOffset).
CUMULUS_FN Vec4 odRotateUnit(Vec4 unit, Real rotation) {
  Real b = unit.y - rotation / (2.0 * PARTICLE_PI);
  return Vec4(unit.x, b - floor(b), unit.z, unit.w);
}

// Angles of the centre of texel (i, j, k, l) of a LUT of size n.
CUMULUS_FN Vec4 odTexelAngles(IVec4 t, IVec4 n) {
  return Vec4(PARTICLE_PI * (Real(t.x) + 0.5) / Real(n.x), 2.0 * PARTICLE_PI * (Real(t.y) + 0.5) / Real(n.y),
              0.5 * PARTICLE_PI * (Real(t.z) + 0.5) / Real(n.z), 2.0 * PARTICLE_PI * (Real(t.w) + 0.5) / Real(n.w));
}

// ---- the 4D -> 3D packing of the optical-depth LUT
// 3D texel (x, y, z) = (a + n.x * (d % OD_BLOCKS_X), b, c + n.z * (d / OD_BLOCKS_X)). Hardware
// filtering interpolates a, b and c (a and c clamped half a texel inside their block, b with
// repeat addressing: it is periodic); d is interpolated by hand between two fetches, wrapping.
CUMULUS_FN IVec3 odPackedSize(IVec4 n) { return IVec3(n.x * OD_BLOCKS_X, n.y, n.z * (n.w / OD_BLOCKS_X)); }

CUMULUS_FN IVec3 odPackedTexel(IVec4 t, IVec4 n) {
  return IVec3(t.x + n.x * (t.w % OD_BLOCKS_X), t.y, t.z + n.z * (t.w / OD_BLOCKS_X));
}

struct PackedLookup {
  Vec3 uvw0;    // normalised 3D texture coordinate of the first fetch
  Vec3 uvw1;    // of the second
  Real weight;  // of the second fetch
};

CUMULUS_FN PackedLookup odPackedLookup(Vec4 unit, IVec4 n) {
  Real td = unit.w * Real(n.w) - 0.5;
  Real d0 = floor(td);
  int i0 = int(d0);
  int i1 = i0 + 1;
  if (i0 < 0) i0 += n.w;
  if (i1 >= n.w) i1 -= n.w;
  Real ta = clamp(unit.x * Real(n.x), 0.5, Real(n.x) - 0.5);
  Real tc = clamp(unit.z * Real(n.z), 0.5, Real(n.z) - 0.5);
  IVec3 size = odPackedSize(n);
  PackedLookup l;
  l.uvw0 = Vec3((Real(n.x * (i0 % OD_BLOCKS_X)) + ta) / Real(size.x), unit.y,
                (Real(n.z * (i0 / OD_BLOCKS_X)) + tc) / Real(size.z));
  l.uvw1 = Vec3((Real(n.x * (i1 % OD_BLOCKS_X)) + ta) / Real(size.x), unit.y,
                (Real(n.z * (i1 / OD_BLOCKS_X)) + tc) / Real(size.z));
  l.weight = td - d0;
  return l;
}

// ---- phase functions (normalised over the sphere)
CUMULUS_FN Real henyeyGreenstein(Real g, Real cosTheta) {
  Real d = max(1.0 + g * g - 2.0 * g * cosTheta, 1e-9);
  return (1.0 - g * g) / (4.0 * PARTICLE_PI * d * sqrt(d));
}

CUMULUS_FN Real cornetteShanks(Real g, Real cosTheta) {
  Real k = 3.0 / (8.0 * PARTICLE_PI) * (1.0 - g * g) / (2.0 + g * g);
  Real d = max(1.0 + g * g - 2.0 * g * cosTheta, 1e-9);
  return k * (1.0 + cosTheta * cosTheta) / (d * sqrt(d));
}

// ---- ray and sphere
// Distances (near, far) where the ray o + t d (unit d) crosses the sphere of radius R at the
// origin; near > far when it misses.
CUMULUS_FN Vec2 raySphere(Vec3 o, Vec3 d, Real R) {
  Real b = dot(o, d);
  Real c = dot(o, o) - R * R;
  Real disc = b * b - c;
  if (disc < 0.0) return Vec2(1.0, -1.0);
  Real q = sqrt(disc);
  return Vec2(-b - q, -b + q);
}

// ---- scattering LUTs (homogeneous sphere; see renderer/lut/scattering.hpp)
// Axes: start zenith from the light [0, pi], view azimuth [0, pi] in the tangent frame (t1 in
// the plane of the light axis towards increasing zenith, t2 = n x t1; the mirror symmetry
// about that plane folds the azimuth into [0, pi]), view angle from the inward normal
// [0, pi / 2], density level. Cell-centred texels.
struct ScatRay {
  Vec3 start;  // on the unit sphere
  Vec3 view;   // camera ray direction, into the sphere
};

// The ray of the centre of texel t (levels ignored), light along +Z, start in the x-z plane.
CUMULUS_FN ScatRay scatTexelRay(IVec4 t, IVec4 n) {
  Real zen = PARTICLE_PI * (Real(t.x) + 0.5) / Real(n.x);
  Real az = PARTICLE_PI * (Real(t.y) + 0.5) / Real(n.y);
  Real vzen = 0.5 * PARTICLE_PI * (Real(t.z) + 0.5) / Real(n.z);
  Vec3 p = Vec3(sin(zen), 0.0, cos(zen));
  Vec3 t1 = Vec3(cos(zen), 0.0, -sin(zen));
  Vec3 t2 = cross(p, t1);
  ScatRay r;
  r.start = p;
  r.view = -p * cos(vzen) + (t1 * cos(az) + t2 * sin(az)) * sin(vzen);
  return r;
}

// Normalised (x, y, z) LUT coordinates of a camera ray entering the unit sphere at `start`
// along `view`, for light from unit direction `toLight`.
CUMULUS_FN Vec3 scatUnitFromRay(Vec3 start, Vec3 view, Vec3 toLight) {
  Real c = clamp(dot(start, toLight), -1.0, 1.0);
  Real zen = acos(c);
  Vec3 t1 = start * c - toLight;  // in the plane of the light axis, towards increasing zenith
  Real l1 = length(t1);
  // At the poles the azimuth is meaningless (the problem is symmetric about the light axis).
  t1 = l1 > 1e-6 ? t1 / l1 : normalize(abs(start.x) < 0.9 ? cross(start, Vec3(1.0, 0.0, 0.0)) : cross(start, Vec3(0.0, 1.0, 0.0)));
  Vec3 t2 = cross(start, t1);
  Real vzen = acos(clamp(-dot(view, start), 0.0, 1.0));
  Real vaz = abs(atan(dot(view, t2), dot(view, t1)));
  return Vec3(zen / PARTICLE_PI, vaz / PARTICLE_PI, vzen / (0.5 * PARTICLE_PI));
}

// Continuous level coordinate of an optical radius sigma_t R (levels at r0 * 2^k).
CUMULUS_FN Real scatLevel(Real opticalRadius, Real minOpticalRadius) {
  return log2(max(opticalRadius, 1e-9) / minOpticalRadius);
}

// 3D packing: (x, y, z + n.z * level); hardware filtering on x, y and z (clamped inside its
// block), levels interpolated by hand between two fetches.
CUMULUS_FN IVec3 scatPackedSize(IVec4 n) { return IVec3(n.x, n.y, n.z * n.w); }

struct ScatLookup {
  Vec3 uvw0;
  Vec3 uvw1;
  Real weight;   // of the second fetch
  Real thinScale; // below the first level: single ~ tau, applied by the caller to single scattering
};

CUMULUS_FN ScatLookup scatPackedLookup(Vec3 unit, Real level, IVec4 n) {
  Real l = clamp(level, 0.0, Real(n.w - 1));
  Real l0 = floor(l);
  int i0 = int(l0);
  int i1 = min(i0 + 1, n.w - 1);
  Real tz = clamp(unit.z * Real(n.z), 0.5, Real(n.z) - 0.5);
  Real depth = Real(n.z * n.w);
  ScatLookup r;
  r.uvw0 = Vec3(unit.x, unit.y, (Real(i0 * n.z) + tz) / depth);
  r.uvw1 = Vec3(unit.x, unit.y, (Real(i1 * n.z) + tz) / depth);
  r.weight = l - l0;
  // Optically thinner than the first level: single scattering grows linearly with the optical
  // radius (multiple scattering quadratically) in the thin limit.
  r.thinScale = level < 0.0 ? exp2(level) : 1.0;
  return r;
}
// ---- proxy geometry: what the rasterizer draws for a particle
// Every covered pixel runs the whole shading (lavapipe executes both sides of a branch and
// everything after a discard), so the proxy should hug the ellipsoid's projection. Seen from
// outside, the ellipsoid's silhouette is a planar ellipse: in the particle's unit-sphere frame,
// with the camera at e (|e| > 1), the circle x . e = 1 of radius sqrt(1 - 1/|e|^2) around e/|e|^2.
// A regular PROXY_SIDES-gon circumscribing that circle in its plane, mapped back to the world,
// projects onto a polygon circumscribing the projected silhouette (projection from the camera
// keeps tangency and containment for points in front of it). Nearer than PROXY_MIN_DISTANCE (in
// radii, also with the camera inside) the same vertices draw a screen rectangle instead
// (nearProxyClip).
//
// Why a hexagon (1.103 x the ellipse's area) and not a tighter polygon: lavapipe shades 4 x 4
// pixel blocks, once per triangle that touches the block, so a block an inner edge of the fan
// crosses is shaded twice, and near the fan's apex, where every triangle meets, up to once per
// triangle. A 14-gon (1.017 x the area, 12 slivers) cost 1.3-1.4 x the hexagon's particle pass
// (4, 5, 7 and 8 sides measured too: 5-8 within noise of each other, 4 sides, 1.27 x the area,
// slower).
// Why only the fan's 12 vertices: lavapipe runs the vertex shader and its per-vertex pipeline on
// one thread, for every vertex of a non-indexed draw; the 36 of the bounding box drawn near the
// camera before (24 of them empty triangles for the hexagon) cost ~12-19 ms of a ~90 ms particle
// pass over the 12 (default scene, two measurements).
#define PROXY_SIDES 6
#define PROXY_POLYGON_TRIANGLES (PROXY_SIDES - 2)  // the fan's
#define PROXY_VERTICES (3 * PROXY_POLYGON_TRIANGLES)
const Real PROXY_MIN_DISTANCE = 1.25;

// The polygon corner (0 .. PROXY_SIDES - 1) of the fan's vertex `vertex` (0 .. PROXY_VERTICES - 1):
// triangle t is (0, t + 1, t + 2).
CUMULUS_FN int proxyFanCorner(int vertex) {
  int corner = vertex % 3;
  return corner == 0 ? 0 : vertex / 3 + corner;
}

// Near a particle (nearer than PROXY_MIN_DISTANCE radii, or inside it) its silhouette is no
// ellipse, or none at all: the fan then covers a rectangle of clip space, x and y in
// [lo, hi] (x right, y down), as its first two triangles (corners 3 to 5 are corner 3, so the
// other two are empty): clouds/particles.vert draws the whole view so.
// The corners go round with the angle from +x towards +y, which in Vulkan's framebuffer (y down)
// is clockwise: a back face, as the polygon's triangles are, which culling the front faces keeps.
CUMULUS_FN Vec2 nearProxyClip(Vec2 lo, Vec2 hi, int vertex) {
  int corner = min(proxyFanCorner(vertex), 3);
  return Vec2(corner == 1 || corner == 2 ? hi.x : lo.x, corner >= 2 ? hi.y : lo.y);
}

// Vertex `vertex` (0 .. PROXY_VERTICES - 1) of the silhouette polygon of the ellipsoid with
// centre `centre` and semi-axes ax, ay, az (orthogonal; unit direction x radius) in a frame with
// the camera at the origin, as (position, 1); (0, 0, 0, 0) when the camera is too near for it.
// Triangles are wound as faces turned away from the camera: cross(b - a, c - a) points away from
// it.
CUMULUS_FN Vec4 silhouettePolygonVertex(Vec3 centre, Vec3 ax, Vec3 ay, Vec3 az, int vertex) {
  Vec3 e = Vec3(dot(-centre, ax) / dot(ax, ax), dot(-centre, ay) / dot(ay, ay), dot(-centre, az) / dot(az, az));
  Real d2 = dot(e, e);
  if (d2 < PROXY_MIN_DISTANCE * PROXY_MIN_DISTANCE) return Vec4(0.0);
  Vec3 n = e / sqrt(d2);
  Vec3 u = normalize(cross(n, abs(n.y) < 0.9 ? Vec3(0.0, 1.0, 0.0) : Vec3(1.0, 0.0, 0.0)));
  Vec3 v = cross(u, n);  // cross(u, v) = -n: away from the camera
  Real angle = 2.0 * PARTICLE_PI * Real(proxyFanCorner(vertex)) / Real(PROXY_SIDES);
  Real radius = sqrt(1.0 - 1.0 / d2) / cos(PARTICLE_PI / Real(PROXY_SIDES));
  Vec3 x = e / d2 + (u * cos(angle) + v * sin(angle)) * radius;
  return Vec4(centre + ax * x.x + ay * x.y + az * x.z, 1.0);
}
