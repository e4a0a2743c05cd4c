// Volume-aware blending (Yusov 2014, section 5.4), shared by the GPU passes and the CPU tests
// (see shared/prelude.h for the rules).
//
// Each pixel keeps one open layer: a segment [front_m, back_m] of the view ray holding optical
// depth `tau` and sending `radiance` towards the camera (premultiplied: already times its
// opacity 1 - e^-tau), and behind it everything committed so far as (radiance, transmittance).
// Particles arrive back to front. One that overlaps the open layer is merged with it as one
// medium: the union is cut into a front, an intersection and a back piece; in the intersection
// the extinctions add and the source (radiance per unit opacity) is the extinction-weighted mean
// of the two; the pieces are composited front to back. A particle that does not overlap commits
// the open layer and becomes the new one. Two overlapping homogeneous particles are merged
// exactly; a merged layer is then treated as homogeneous, which is the method's approximation.

struct VolumeLayer {
  Real front_m;
  Real back_m;
  Real tau;
  Vec3 radiance;
};

struct VolumeBlendState {
  VolumeLayer open;  // tau == 0: no open layer yet
  Vec4 behind;       // rgb radiance of everything committed (behind `open`); a = its transmittance
};

// 1 - e^-tau without the cancellation of small tau.
CUMULUS_FN Real vbOpacity(Real tau) {
  return tau < 1e-3 ? tau * (1.0 - 0.5 * tau + tau * tau / 6.0) : 1.0 - exp(-tau);
}

CUMULUS_FN VolumeLayer vbLayer(Real front_m, Real back_m, Real tau, Vec3 radiance) {
  VolumeLayer l;
  l.front_m = front_m;
  l.back_m = back_m;
  l.tau = tau;
  l.radiance = radiance;
  return l;
}

CUMULUS_FN VolumeBlendState vbEmpty() {
  VolumeBlendState s;
  s.open = vbLayer(0.0, 0.0, 0.0, Vec3(0.0));
  s.behind = Vec4(0.0, 0.0, 0.0, 1.0);
  return s;
}

CUMULUS_FN bool vbOverlap(VolumeLayer a, VolumeLayer b) {
  return a.front_m < b.back_m && b.front_m < a.back_m;
}

// The source of a homogeneous layer: the radiance it would send if it were opaque.
CUMULUS_FN Vec3 vbSource(VolumeLayer l) {
  Real o = vbOpacity(l.tau);
  return o > 0.0 ? l.radiance / o : Vec3(0.0);
}

// A homogeneous piece of extinction `sigma` per m, source `source` and length `length_m`:
// its premultiplied radiance (rgb) and optical depth (a).
CUMULUS_FN Vec4 vbPiece(Real sigma, Vec3 source, Real length_m) {
  Real tau = sigma * max(length_m, 0.0);
  return Vec4(source * vbOpacity(tau), tau);
}

// a and b overlap (vbOverlap).
CUMULUS_FN VolumeLayer vbMerge(VolumeLayer a, VolumeLayer b) {
  Real sigmaA = a.tau / max(a.back_m - a.front_m, 1e-6);
  Real sigmaB = b.tau / max(b.back_m - b.front_m, 1e-6);
  Vec3 sourceA = vbSource(a);
  Vec3 sourceB = vbSource(b);
  Real front = min(a.front_m, b.front_m);
  Real back = max(a.back_m, b.back_m);
  Real inFront = max(a.front_m, b.front_m);
  Real inBack = min(a.back_m, b.back_m);
  bool aStarts = a.front_m <= b.front_m;
  bool aEnds = a.back_m >= b.back_m;
  Vec4 first = vbPiece(aStarts ? sigmaA : sigmaB, aStarts ? sourceA : sourceB, inFront - front);
  Real sigmaBoth = sigmaA + sigmaB;
  Vec3 sourceBoth = sigmaBoth > 0.0 ? (sourceA * sigmaA + sourceB * sigmaB) / sigmaBoth : Vec3(0.0);
  Vec4 middle = vbPiece(sigmaBoth, sourceBoth, inBack - inFront);
  Vec4 last = vbPiece(aEnds ? sigmaA : sigmaB, aEnds ? sourceA : sourceB, back - inBack);
  Vec3 radiance = Vec3(first) + exp(-first.w) * (Vec3(middle) + exp(-middle.w) * Vec3(last));
  return vbLayer(front, back, a.tau + b.tau, radiance);
}

// `l` in front of `behind` (radiance, transmittance).
CUMULUS_FN Vec4 vbInFront(VolumeLayer l, Vec4 behind) {
  Real t = exp(-l.tau);
  return Vec4(l.radiance + Vec3(behind) * t, behind.w * t);
}

// The next particle (back to front) as a layer `p`.
CUMULUS_FN VolumeBlendState vbAdd(VolumeBlendState s, VolumeLayer p) {
  if (s.open.tau <= 0.0) {
    s.open = p;
  } else if (vbOverlap(s.open, p)) {
    s.open = vbMerge(s.open, p);
  } else if (p.front_m >= s.open.back_m) {
    // Sorted by centre, a small particle can lie wholly behind a large open one: it goes
    // between the open layer and what is committed (exact when nothing committed is nearer).
    s.behind = vbInFront(p, s.behind);
  } else {
    s.behind = vbInFront(s.open, s.behind);
    s.open = p;
  }
  return s;
}

// Everything, as (radiance, transmittance).
CUMULUS_FN Vec4 vbResolve(VolumeBlendState s) { return vbInFront(s.open, s.behind); }

// Plain back-to-front "over" of the same layers, for comparison: (radiance, transmittance).
CUMULUS_FN Vec4 vbOver(Vec4 behind, VolumeLayer p) { return vbInFront(p, behind); }
