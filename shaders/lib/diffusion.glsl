// Light diffusing through a cloud, between its particles: the two-stream (Eddington) solution
// for a conservative layer (no absorption) lit by a beam, in similarity-scaled optical depth
// (1 - g) tau, so that a forward-peaked phase function of asymmetry g diffuses like an isotropic
// one with 1 - g of the extinction. Shared by the GPU and the CPU (see shared/prelude.h).
//
// Each particle is shaded from the reference particle's tables as if alone in the sunlight that
// reaches it; the cloud around it adds the light that has scattered in other particles. Along
// the sun's direction through the point a pixel sees, the column of cloud is taken as a slab:
// tauToward of it between the point and the sun, tauAway beyond. With a = b (1 - g), the slab
// transmits T = 1 / (1 + a (tauToward + tauAway)), and at the point the diffuse fluxes per unit
// flux of the beam arriving at the slab are
//   away from the sun:  T (1 + a tauAway), less the direct beam exp(-tauToward),
//   back towards it:    T a tauAway,
// so the slab reflects R = 1 - T at its lit side and transmits T at the other
// (Diffusion.* in tests/clouds_test.cpp: both ends, and a Monte Carlo slab).
//
// b is 3/4 in the Eddington approximation for light arriving diffuse; a beam goes about one
// transport mean free path into the slab before it diffuses, and Monte Carlo slabs lit by a
// beam at normal incidence with g = 0.85 (optical depth 5-60, Diffusion.SlabMatchesMonteCarlo)
// are fitted by b = 0.52 to within 0.043 in R and T (0.014 from optical depth 10), where 3/4
// misses T by up to 0.12.

const Real DIFFUSION_PI = 3.14159265358979323846;
const Real DIFFUSION_B = 0.52;

// The part of diffuse light (skylight, light from the ground) that crosses a conservative slab of
// optical depth tau: the Eddington two-stream value for diffuse incidence, 1 / (1 + 3/4 (1 - g) tau).
CUMULUS_FN Real diffuseTransmission(Real tau, Real g) { return 1.0 / (1.0 + 0.75 * (1.0 - g) * tau); }

// (away, back): the diffuse fluxes without the direct beam, per unit flux of the beam arriving
// at the slab; g is the asymmetry of the medium's phase function.
CUMULUS_FN Vec2 diffuseFluxes(Real tauToward, Real tauAway, Real g) {
  Real a = DIFFUSION_B * (1.0 - g);
  Real t = 1.0 / (1.0 + a * (tauToward + tauAway));
  Vec2 r;
  r.x = max(t * (1.0 + a * tauAway) - exp(-tauToward), 0.0);
  r.y = t * a * tauAway;
  return r;
}

// A slab is as wide as it is long; a cloud is not, and light diffusing through it also leaves
// through its sides. Seen across the sun, the cloud layer is a strip of vertical optical depth
// tauVertical, and diffusion (a conservative medium in similarity-scaled depth) along a strip
// whose top and base let light out falls as exp(-pi x / W) with the distance x along it, W the
// strip's scaled depth plus the extrapolation length (0.7104 transport mean free paths, the
// Milne problem's) on either side: its lowest mode, sin(pi z / W) across. The sun's rays
// through a point run cos(elevation) of their length along the layer, so the light arriving
// along them falls as exp(-rate x tau towards the sun), with rate below (per unit optical depth).
// The strip's side is not all that is lit: the sun also enters its top all along it, which
// slows the fall. DIFFUSION_LEAK scales the strip's rate for that, fitted against the Monte Carlo
// reference of whole frames (cumulus reference; README, "Checking the light"): 0.35 over
// clouds_backlit, default, clouds_low_sun and clouds_above with the outline's billows off (0.25
// and 0.5 fit worse; 1, the bare strip, darkens the darkest quarter to 0.5-0.6 of the reference's).
const Real DIFFUSION_LEAK = 0.35;
const Real DIFFUSION_EXTRAPOLATION = 0.7104;

// The leak's rate per unit optical depth towards the sun, for a layer of vertical optical depth
// tauVertical (its whole column through the particle) with the sun at sinElevation above the
// layer's plane.
CUMULUS_FN Real lateralLeakRate(Real sinElevation, Real tauVertical, Real g) {
  Real cosElevation = sqrt(max(1.0 - sinElevation * sinElevation, 0.0));
  Real w = (1.0 - g) * tauVertical + 2.0 * DIFFUSION_EXTRAPOLATION;
  return DIFFUSION_LEAK * DIFFUSION_PI * cosElevation * (1.0 - g) / w;
}

// The light a point of a particle gets from the rest of its cloud: the slab of the whole column
// through the point (the other particles' tauOthersToward and tauOthersAway, the particle's own
// tauSelfToward and tauSelfAway on either side of the point), times the part `leak` that has
// not left through the cloud's sides on the way (exp(-lateralLeakRate x the depth towards the
// sun); 1 for a slab), less what the particle alone would diffuse in the part `occlusion` of
// the beam that reaches it, which its own tables already give. Zero for a particle with no
// other in its column. The slab's flux away from the sun is taken less the direct beam that
// reaches the point, occlusion x exp(-tauSelfToward), rather than the slab's own
// exp(-tauOthersToward - tauSelfToward): the shading gives that beam per pixel (the sun depth
// map), often more than the slab's own depth towards the sun lets through, and the light must
// not arrive both ways. With occlusion = exp(-tauOthersToward) the two are the same.
CUMULUS_FN Vec2 cloudDiffuseFluxes(Real tauOthersToward, Real tauSelfToward, Real tauSelfAway, Real tauOthersAway,
                                   Real occlusion, Real leak, Real g) {
  Real tauToward = tauOthersToward + tauSelfToward;
  // The leak takes diffuse light only: the beam does not leave sideways.
  Vec2 withCloud = diffuseFluxes(tauToward, tauSelfAway + tauOthersAway, g) * leak;
  withCloud.x = max(withCloud.x + exp(-tauToward) - occlusion * exp(-tauSelfToward), 0.0);
  Vec2 alone = diffuseFluxes(tauSelfToward, tauSelfAway, g) * occlusion;
  return max(withCloud - alone, Vec2(0.0));
}

// The vertical optical depth of a particle's own solid through its centre (the diffusion's
// extinction selfSigma), radiusY its vertical radius and cut its flat base in unit-sphere y
// (in [-1, 0]): up to its top and down to its base.
CUMULUS_FN Real particleVerticalDepth(Real selfSigma, Real radiusY_m, Real cut) {
  return selfSigma * radiusY_m * (1.0 + min(-cut, 1.0));
}

// The diffuse radiance that reaches a viewer looking along unit `viewDir` (from the viewer into
// the cloud), per unit beam flux: each stream as a Lambertian (flux / pi) hemisphere, crossfaded
// by the angle to the sun (`toSun`, unit) so that looking towards the sun sees the stream
// travelling away from it, and looking away from the sun the stream coming back.
CUMULUS_FN Real diffuseRadianceTowards(Vec2 fluxes, Vec3 viewDir, Vec3 toSun) {
  Real w = 0.5 + 0.5 * dot(viewDir, toSun);
  return (fluxes.x * w + fluxes.y * (1.0 - w)) / DIFFUSION_PI;
}

// Distances from a point `p` inside the unit sphere to its surface along +d (x) and -d (y), in
// units of 1 / |d| (metres when d is a world direction in unit-sphere units per metre).
CUMULUS_FN Vec2 distancesToUnitSphere(Vec3 p, Vec3 d) {
  Real a = max(dot(d, d), 1e-20), b = dot(p, d), c = min(dot(p, p) - 1.0, 0.0);
  Real root = sqrt(max(b * b - a * c, 0.0));
  Vec2 r;
  r.x = max((root - b) / a, 0.0);
  r.y = max((root + b) / a, 0.0);
  return r;
}

// The part of the diffuse light a cloud sends out per unit area of its surface, for the fluxes
// above, which are per unit area across the sun's beam. For a cloud as wide as a layer (a slab
// whose depth along the sun is its vertical depth over mu0, the sine of the sun's elevation) the
// light that one beam's cross-section brings in leaves through 1 / mu0 as much of the slab's
// top and base, so its flux there is mu0 x the beam's (a Monte Carlo of oblique slabs,
// Diffusion.ObliqueSlabMatchesMonteCarlo); a tower lit through its side has a column along the
// sun much shorter than its height over mu0, and keeps the beam's flux. Between the two the
// factor follows mu0 tauSun / tauVertical (1 for a slab, towards 0 for a tower), clamped.
CUMULUS_FN Real slabExitFactor(Real mu0, Real tauSunColumn, Real tauVerticalColumn) {
  Real m = clamp(mu0, 0.05, 1.0);
  Real slab = clamp(m * tauSunColumn / max(tauVerticalColumn, 1e-6), 0.0, 1.0);
  return mix(1.0, m, slab);
}
