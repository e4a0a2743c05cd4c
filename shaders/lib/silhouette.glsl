// A particle's outline broken into billows: per pixel, where the view ray passes near the rim of
// the particle's unit sphere, its opacity (and the single scattering that goes with it) is
// scaled by silhouetteCoverage, which moves the rim inwards by a noise on the sphere. Shared by the GPU and the CPU (see shared/prelude.h).
//
// Why per pixel: the optical-depth LUT holds the reference particle's density averaged along
// each chord, and a cumulus particle is so thick (tau ~ 25 through the middle) that even a chord
// grazing the rim is opaque; noise in the reference density only changes how dark the rim is,
// never where it lies, so every particle's outline was a smooth ellipse and a cloud's edge a
// chain of round puffs. Moving the rim itself needs the noise where the rim is seen.
//
// The rim is measured by e = 1 - rho^2, where rho is the distance of the ray's closest approach
// to the centre (in radii): e = 0 on the geometric outline, 1 through the centre. The noise is
// evaluated at the closest point's direction on the sphere, so the billows stay fixed to the
// particle as the camera moves. Needs lib/hash.glsl.

const Real SIL_FREQUENCY = 2.5;  // lattice cells per radius: about 6 billows around an outline
const Real SIL_DETAIL = 2.7;     // the second octave's frequency over the first's (weight 1/3)
// How far in the lowest noise moves the rim, in e: 0.6 is a rim at 0.63 of the radius. The mean
// noise (0.5) moves it to e = 0.3 (0.84 of the radius), which keeps 0.7 of the disc's area at
// any pixel size (silhouetteCoverage). The particle sizes were not raised to make up for it
// (fragments cost), and the shadows (light occlusion, shaft map) still see whole ellipsoids.
const Real SIL_DEPTH = 0.6;
// The width in e over which the opacity rises, centred on the moved rim: at least SIL_SOFTNESS,
// and a pixel and a half where a pixel spans more (far outlines must not alias), up to SIL_DEPTH
// (twice the mean rim, so that the transition stays inside the geometric outline).
const Real SIL_SOFTNESS = 0.04;
const Real SIL_PIXELS = 1.5;

// A lattice point's value in [0, 1).
CUMULUS_FN Real silhouetteLattice(IVec3 c, UInt seed) {
  UInt h = hashLowbias32(seed ^ hashLowbias32(UInt(c.x) ^ hashLowbias32(UInt(c.y) ^ hashLowbias32(UInt(c.z)))));
  return hashUnit24(h);
}

// Value noise in [0, 1): the lattice values interpolated with a smooth (C1) fade.
CUMULUS_FN Real silhouetteValueNoise(Vec3 p, UInt seed) {
  Vec3 f = floor(p);
  IVec3 c = IVec3(f);
  Vec3 t = p - f;
  t = t * t * (3.0 - 2.0 * t);
  Real x00 = mix(silhouetteLattice(c, seed), silhouetteLattice(c + IVec3(1, 0, 0), seed), t.x);
  Real x10 = mix(silhouetteLattice(c + IVec3(0, 1, 0), seed), silhouetteLattice(c + IVec3(1, 1, 0), seed), t.x);
  Real x01 = mix(silhouetteLattice(c + IVec3(0, 0, 1), seed), silhouetteLattice(c + IVec3(1, 0, 1), seed), t.x);
  Real x11 = mix(silhouetteLattice(c + IVec3(0, 1, 1), seed), silhouetteLattice(c + IVec3(1, 1, 1), seed), t.x);
  return mix(mix(x00, x10, t.y), mix(x01, x11, t.y), t.z);
}

// The rim noise at a unit direction of the particle's frame, in [0, 1]: two octaves, their
// narrower-than-uniform spread stretched back (x 1.6 about 0.5) and clamped.
CUMULUS_FN Real silhouetteNoise(Vec3 onSphere, UInt seed) {
  Vec3 p = onSphere * SIL_FREQUENCY;
  Real n = (2.0 * silhouetteValueNoise(p, seed) + silhouetteValueNoise(p * SIL_DETAIL, seed + 1u)) / 3.0;
  return clamp(0.5 + 1.6 * (n - 0.5), 0.0, 1.0);
}

// The transition's width in e for a pixel across which e changes by ePerPixel (the larger of its
// steps to the pixel's neighbours: silhouetteRimStep). Measured, not derived
// from the particle's size: across a flattened particle seen edge-on, or across the flat base's
// rim, e changes several times faster than across a round outline of the same area, and a
// width set from the mean radius left those outlines under a pixel wide, in stair steps.
CUMULUS_FN Real silhouetteSoftness(Real ePerPixel) { return clamp(SIL_PIXELS * ePerPixel, SIL_SOFTNESS, SIL_DEPTH); }

// How much of the billowing a particle shows: all of it while a pixel spans under 0.15 of its
// radius (the particle over 13 pixels across), none once a pixel spans 0.4 (5 pixels), where the
// noise gives way to its mean (a plain ellipse with the same area) as billows cannot be drawn.
CUMULUS_FN Real silhouetteDetail(Real pixelRadii) { return 1.0 - smoothstep(0.15, 0.4, pixelRadii); }

// The factor on a ray's opacity at rim measure e (silhouetteRim; 1 - rho^2 for the sphere), rim
// noise n, the transition's width and the detail shown: 0 outside the moved rim, 1 inside it.
// The noise places the moved rim between softness / 2 and SIL_DEPTH - softness / 2 and the
// transition is centred on it, so it stays within e in [0, SIL_DEPTH] and the mean rim is
// SIL_DEPTH / 2 at any width; silhouetteTransitionStart is where it begins.
CUMULUS_FN Real silhouetteTransitionStart(Real n, Real softness, Real detail) {
  return (SIL_DEPTH - softness) * (1.0 - mix(0.5, n, detail));
}
CUMULUS_FN Real silhouetteCoverage(Real e, Real n, Real softness, Real detail) {
  Real start = silhouetteTransitionStart(n, softness, detail);
  return smoothstep(start, start + softness, e);
}

// How near the outline of a particle's cut solid a ray passes, as e in [0, 1] (0 on it): for the
// sphere, e = 1 - rho^2 of the ray's closest approach rho (in radii). Where the flat base cuts
// the chord to under half of the sphere's (`chordLeft`, the share left), as at the base's far
// edge seen from below, the solid's outline is the base's rim and rho does not show it: there e
// is at most twice the share left, so the base's rim billows too and is not a smooth, aliased
// arc. A chord through the middle keeps over half (0.7 from straight above a base at -0.4).
CUMULUS_FN Real silhouetteRim(Real rho2, Real chordLeft) { return clamp(min(1.0 - rho2, 2.0 * chordLeft), 0.0, 1.0); }

// The ray origin + t dir against the unit sphere cut flat at y = cut (origin and dir in its
// unit-sphere frame; dir need not be unit, t is in its units): the closest approach and the
// chord, of the sphere and of the cut solid. |q + t dq| = 1 is a t^2 + 2 b t + c = 0; its
// discriminant b^2 - a c cancels badly for far particles (|origin| ~ 200 at 40 km) in float, the
// same value as a (1 - rho^2) does not. The particle shading takes its chord from here too.
struct CutSphereChord {
  Real tMid;        // the closest approach
  Real rho2;        // its squared distance from the centre
  Real halfChord;   // half the sphere's chord (0 when the ray misses it)
  Real t0, t1;      // the cut solid's chord (t1 <= t0: none)
  bool levelBelow;  // the ray runs level with the base and under it
};
CUMULUS_FN CutSphereChord cutSphereChord(Vec3 origin, Vec3 dir, Real cut) {
  CutSphereChord c;
  Real a = dot(dir, dir);
  c.tMid = -dot(origin, dir) / a;
  Vec3 closest = origin + dir * c.tMid;
  c.rho2 = dot(closest, closest);
  c.halfChord = sqrt(max(a * (1.0 - c.rho2), 0.0)) / a;
  c.t0 = c.tMid - c.halfChord;
  c.t1 = c.tMid + c.halfChord;
  c.levelBelow = false;
  if (abs(dir.y) > 1e-9) {
    Real tc = (cut - origin.y) / dir.y;
    if (dir.y > 0.0) c.t0 = max(c.t0, tc); else c.t1 = min(c.t1, tc);
  } else if (origin.y < cut) {
    c.levelBelow = true;
  }
  return c;
}

// The rim measure of the ray origin + t dir through the unit sphere cut flat at y = cut (as
// cutSphereChord), extended below 0 outside the cut solid's outline, continuously: 1 - rho^2
// (< 0) where the ray misses the sphere, twice the (negative) share of the chord the base leaves
// where it cuts the chord away. Inside, it is silhouetteRim.
CUMULUS_FN Real silhouetteRimSigned(Vec3 origin, Vec3 dir, Real cut) {
  CutSphereChord c = cutSphereChord(origin, dir, cut);
  if (c.rho2 >= 1.0) return 1.0 - c.rho2;
  if (c.levelBelow) return min(1.0 - c.rho2, 2.0 * (origin.y - cut));  // level with the base and under it
  return min(1.0 - c.rho2, (c.t1 - c.t0) / c.halfChord);
}

// The rim measure (silhouetteRim) of the ray, or -1 when it misses the cut solid.
CUMULUS_FN Real silhouetteRimOfRay(Vec3 origin, Vec3 dir, Real cut) {
  Real e = silhouetteRimSigned(origin, dir, cut);
  return e > 0.0 ? min(e, 1.0) : -1.0;
}

// The directions a pixel aside from unit view direction dir, k = 0 or 1 (unit, across the view
// and each other), times the pixel's angle: where silhouetteRimStep looks.
CUMULUS_FN Vec3 silhouettePixelSide(Vec3 dir, int k) {
  Vec3 side = normalize(cross(dir, abs(dir.y) < 0.9 ? Vec3(0.0, 1.0, 0.0) : Vec3(1.0, 0.0, 0.0)));
  return k == 0 ? side : cross(dir, side);
}

// How much the rim measure changes from the pixel's ray (measure e) to the rays along its two
// neighbours (from origin, in the unit-sphere frame): silhouetteSoftness's ePerPixel. Outside the
// outline the signed measure goes on falling, so the outermost pixel sees the full step to a
// neighbour that misses, on whichever side of the particle the neighbours lie.
CUMULUS_FN Real silhouetteRimStep(Vec3 origin, Real e, Vec3 neighbour1, Vec3 neighbour2, Real cut) {
  return max(abs(silhouetteRimSigned(origin, neighbour1, cut) - e), abs(silhouetteRimSigned(origin, neighbour2, cut) - e));
}

// Whether a ray at rim measure e can be eroded at all (the noise is needed only then).
CUMULUS_FN bool silhouetteNear(Real e) { return e < SIL_DEPTH; }
