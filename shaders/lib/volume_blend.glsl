// Volume-aware blending (Yusov 2014, section 5.4), shared by the GPU passes and the CPU tests
// (see shared/prelude.h for the rules).
//
// Each pixel keeps one open layer: a segment [front_m, back_m] of the view ray holding optical
// depth `tau` and sending `radiance` towards the camera (premultiplied: already times its
// opacity 1 - e^-tau), and behind it everything committed so far as (radiance, transmittance).
// Particles arrive back to front. One that overlaps the open layer is merged with it as one
// medium: the union is cut at the ends of both (and of the open layer's two parts, below); in
// each piece the extinctions add and the source (radiance per unit opacity) is the
// extinction-weighted mean; the pieces are composited front to back. A particle that does not
// overlap commits the open layer and becomes the new one. Two overlapping homogeneous particles
// are merged exactly; a merged layer then has one source, which is the method's approximation.
//
// Unlike the paper's layer, ours keeps its extinction in two parts, a front part [front_m,
// split_m] holding tauFront and the rest behind it: the merge's first piece and everything
// after it. Homogenised over the whole union, a merged layer spread a far particle's optical
// depth up to the camera: inside fog, the particles around the camera that merged after it were
// outweighed in the next intersection by that far particle's extinction, and where the first
// of them had just missed the far one instead (committing it) the picture changed by ~15 %,
// along hard-edged arcs (clouds_inside). Against a ray march, of the largest source: three random
// particles, worst error 0.235 -> 0.052, mean 0.0062 -> 0.0020
// (VolumeBlend.ThreeParticlesStayCloseToTheMarch); fog around the camera, the jump where the
// first fog particle's end crosses the far one's front 0.165 -> 0.008
// (VolumeBlend.FogAroundTheCameraIsContinuousAndNearTheMarch). The limit: when the first piece is
// a sliver (a particle starting just in front of another), the rest behind it is homogenised
// again (that test's second case: 0.023). A split chosen by least squares over the pieces did
// better there in a Python model (0.007) and slightly worse on random triples (mean 0.0023).

struct VolumeLayer {
  Real front_m;
  Real back_m;
  Real tau;
  Vec3 radiance;
  Real split_m;   // [front_m, split_m] holds tauFront; [split_m, back_m] the rest (split_m = back_m: one part)
  Real tauFront;
};

struct VolumeBlendState {
  VolumeLayer open;  // tau == 0: no open layer yet
  Vec4 behind;       // rgb radiance of everything committed (behind `open`); a = its transmittance
};

// 1 - e^-tau without the cancellation of small tau.
CUMULUS_FN Real vbOpacity(Real tau) {
  return tau < 1e-3 ? tau * (1.0 - 0.5 * tau + tau * tau / 6.0) : 1.0 - exp(-tau);
}

CUMULUS_FN VolumeLayer vbLayer2(Real front_m, Real back_m, Real tau, Vec3 radiance, Real split_m, Real tauFront) {
  VolumeLayer l;
  l.front_m = front_m;
  l.back_m = back_m;
  l.tau = tau;
  l.radiance = radiance;
  l.split_m = split_m;
  l.tauFront = tauFront;
  return l;
}

// A homogeneous layer (one part).
CUMULUS_FN VolumeLayer vbLayer(Real front_m, Real back_m, Real tau, Vec3 radiance) {
  return vbLayer2(front_m, back_m, tau, radiance, back_m, tau);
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

// The source of a layer (it has one): the radiance it would send if it were opaque.
CUMULUS_FN Vec3 vbSource(VolumeLayer l) {
  Real o = vbOpacity(l.tau);
  return o > 0.0 ? l.radiance / o : Vec3(0.0);
}

// A layer's extinction per m at distance x_m (0 outside it).
CUMULUS_FN Real vbSigmaAt(VolumeLayer l, Real x_m) {
  if (x_m < l.front_m || x_m > l.back_m) return 0.0;
  if (x_m <= l.split_m) return l.tauFront / max(l.split_m - l.front_m, 1e-6);
  return (l.tau - l.tauFront) / max(l.back_m - l.split_m, 1e-6);
}

// The composite so far of a merge's pieces (vbMerge).
struct VbPieces {
  Vec3 radiance;
  Real transmittance;
  Real split_m;   // the end of the first piece
  Real tauFront;  // its optical depth
  bool started;
};

// Piece [x0_m, x1_m] of the union of a and b (sources sourceA, sourceB) behind the pieces so far:
// the extinctions add, the source is their extinction-weighted mean.
CUMULUS_FN VbPieces vbAddPiece(VbPieces acc, VolumeLayer a, VolumeLayer b, Vec3 sourceA, Vec3 sourceB, Real x0_m, Real x1_m) {
  Real length_m = x1_m - x0_m;
  if (length_m <= 0.0) return acc;
  Real mid = 0.5 * (x0_m + x1_m);
  Real sigmaA = vbSigmaAt(a, mid);
  Real sigmaB = vbSigmaAt(b, mid);
  Real sigma = sigmaA + sigmaB;
  Real tau = sigma * length_m;
  if (sigma > 0.0) acc.radiance += acc.transmittance * vbOpacity(tau) * (sourceA * sigmaA + sourceB * sigmaB) / sigma;
  acc.transmittance *= exp(-tau);
  if (!acc.started) {
    acc.split_m = x1_m;
    acc.tauFront = tau;
    acc.started = true;
  }
  return acc;
}

// a and b overlap (vbOverlap). The union is cut at every end of either's parts, sorted by a
// fixed network of 12 exchanges (written as loops over a local array, the same sort drew wrong
// pictures in the compute path, clouds/blend.comp, on lavapipe, and right ones in the raster
// path; not looked into further), and the pieces are composited front to back. The result's
// front part is its first piece.
CUMULUS_FN VolumeLayer vbMerge(VolumeLayer a, VolumeLayer b) {
  Real c0 = a.front_m, c1 = a.split_m, c2 = a.back_m, c3 = b.front_m, c4 = b.split_m, c5 = b.back_m;
  Real t;
#define VB_SORT2(x, y) t = min(x, y); y = max(x, y); x = t;
  VB_SORT2(c0, c5) VB_SORT2(c1, c3) VB_SORT2(c2, c4)
  VB_SORT2(c1, c2) VB_SORT2(c3, c4)
  VB_SORT2(c0, c3) VB_SORT2(c2, c5)
  VB_SORT2(c0, c1) VB_SORT2(c2, c3) VB_SORT2(c4, c5)
  VB_SORT2(c1, c2) VB_SORT2(c3, c4)
#undef VB_SORT2
  Vec3 sourceA = vbSource(a);
  Vec3 sourceB = vbSource(b);
  VbPieces acc;
  acc.radiance = Vec3(0.0);
  acc.transmittance = 1.0;
  acc.split_m = c5;
  acc.tauFront = a.tau + b.tau;
  acc.started = false;
  acc = vbAddPiece(acc, a, b, sourceA, sourceB, c0, c1);
  acc = vbAddPiece(acc, a, b, sourceA, sourceB, c1, c2);
  acc = vbAddPiece(acc, a, b, sourceA, sourceB, c2, c3);
  acc = vbAddPiece(acc, a, b, sourceA, sourceB, c3, c4);
  acc = vbAddPiece(acc, a, b, sourceA, sourceB, c4, c5);
  return vbLayer2(c0, c5, a.tau + b.tau, acc.radiance, acc.split_m, min(acc.tauFront, a.tau + b.tau));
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
