// Physically based atmosphere: pure functions shared by the GPU passes (GLSL) and the
// double-precision CPU reference (C++), see shared/prelude.h for the rules.
//
// Model: spherical planet, Rayleigh and Mie scattering with exponential density profiles,
// ozone absorption with a tent profile, after Bruneton & Neyret (2008, revised 2017) for the
// transmittance parameterisation and Hillaire (2020, "A Scalable and Production Ready Sky and
// Atmosphere Rendering Technique") for the multiple-scattering, sky-view and aerial-perspective
// tables. Positions are in the planet frame (origin at the planet centre, +Y up at the world
// origin); r is a radius in metres, mu a cosine with the local vertical.
//
// Table lookups are manual bilinear/trilinear filters over texel fetches, so that the GPU and
// the CPU reference interpolate identically. The includer provides, for each table it uses,
// IVec2 <name>Size() and Vec3 fetch<Name>(IVec2) and defines ATMO_HAS_<NAME> before including:
//   ATMO_HAS_TRANSMITTANCE, ATMO_HAS_MULTISCATTER, ATMO_HAS_IRRADIANCE, ATMO_HAS_SKYVIEW,
//   ATMO_HAS_AERIAL (IVec3 aerialSize(), fetchAerialInscatter(IVec3), fetchAerialTransmittance(IVec3)).

const Real ATMO_PI = 3.14159265358979323846;

// ---------------------------------------------------------------- phase functions
CUMULUS_FN Real rayleighPhase(Real nu) { return 3.0 / (16.0 * ATMO_PI) * (1.0 + nu * nu); }

// Cornette-Shanks (1992): Henyey-Greenstein-like forward peak with a Rayleigh-like (1 + nu^2)
// factor; normalised to 1 over the sphere.
CUMULUS_FN Real cornetteShanksPhase(Real g, Real nu) {
  Real k = 3.0 / (8.0 * ATMO_PI) * (1.0 - g * g) / (2.0 + g * g);
  return k * (1.0 + nu * nu) / pow(max(1.0 + g * g - 2.0 * g * nu, 1e-6), 1.5);
}

CUMULUS_FN Real isotropicPhase() { return 1.0 / (4.0 * ATMO_PI); }

// ---------------------------------------------------------------- geometry
CUMULUS_FN Real clampCosine(Real mu) { return clamp(mu, -1.0, 1.0); }

// The discriminants are written as (R - r)(R + r) + (r mu)^2 rather than r^2 (mu^2 - 1) + R^2:
// in float, r^2 ~ 4e13 loses ~1e6 m^2, which would move the horizon of a camera a few metres
// above the ground by tens of percent.
// The roots of t^2 + 2 r mu t + (r^2 - R^2) are -r mu +- sqrt(disc); where the difference
// cancels (a camera 2 m up looking down: 3.18e6 - (3.18e6 - 4) in float), the root is taken as
// (r^2 - R^2) / (the other root) instead, which has no cancellation.
CUMULUS_FN Real distanceToTopBoundary(AtmosphereParams atm, Real r, Real mu) {
  Real c = (atm.topRadius_m - r) * (atm.topRadius_m + r);  // R^2 - r^2 >= 0 inside
  Real q = sqrt(max(c + (r * mu) * (r * mu), 0.0));
  return mu > 0.0 ? max(c, 0.0) / max(r * mu + q, 1e-9) : max(-r * mu + q, 0.0);
}

CUMULUS_FN Real distanceToBottomBoundary(AtmosphereParams atm, Real r, Real mu) {
  Real c = (r - atm.bottomRadius_m) * (r + atm.bottomRadius_m);  // r^2 - R^2 >= 0 above ground
  Real q = sqrt(max((r * mu) * (r * mu) - c, 0.0));
  return max(c, 0.0) / max(-r * mu + q, 1e-9);
}

// Altitude above the ground at distance t along the ray (r, mu), without forming r^2 ~ 4e13
// (whose float rounding is ~1e6 m^2, half a metre of altitude at the ground).
CUMULUS_FN Real altitudeAlongRay(AtmosphereParams atm, Real r, Real mu, Real t) {
  Real num = t * t + 2.0 * r * mu * t + (r - atm.bottomRadius_m) * (r + atm.bottomRadius_m);
  Real rt = sqrt(max(t * (t + 2.0 * r * mu) + r * r, 0.0));
  return num / (rt + atm.bottomRadius_m);
}

CUMULUS_FN bool rayIntersectsGround(AtmosphereParams atm, Real r, Real mu) {
  return mu < 0.0 && (atm.bottomRadius_m - r) * (atm.bottomRadius_m + r) + (r * mu) * (r * mu) >= 0.0;
}

// Distance to where the ray leaves the atmosphere or hits the ground.
CUMULUS_FN Real distanceToBoundary(AtmosphereParams atm, Real r, Real mu) {
  return rayIntersectsGround(atm, r, mu) ? distanceToBottomBoundary(atm, r, mu) : distanceToTopBoundary(atm, r, mu);
}

// Texel-centre mapping: x in [0,1] maps to the centres of the first and last of n texels.
CUMULUS_FN Real unitToTexel(Real x, int n) { return 0.5 / Real(n) + x * (1.0 - 1.0 / Real(n)); }
CUMULUS_FN Real texelToUnit(Real u, int n) { return (u - 0.5 / Real(n)) / (1.0 - 1.0 / Real(n)); }

// ---------------------------------------------------------------- medium
struct MediumSample {
  Vec3 rayleighScattering;  // per m
  Vec3 mieScattering;       // per m
  Vec3 extinction;          // per m, all constituents
};

CUMULUS_FN MediumSample sampleMedium(AtmosphereParams atm, Real altitude_m) {
  Real h = max(altitude_m, 0.0);
  Real rayleighDensity = exp(-h / atm.rayleighScaleHeight_m);
  Real mieDensity = exp(-h / atm.mieScaleHeight_m);
  Real ozoneDensity = max(0.0, 1.0 - abs(h - atm.ozoneCenterAltitude_m) / atm.ozoneHalfWidth_m);
  MediumSample m;
  m.rayleighScattering = atm.rayleighScattering_per_m * rayleighDensity;
  m.mieScattering = atm.mieScattering_per_m * mieDensity;
  m.extinction = m.rayleighScattering + atm.mieExtinction_per_m * mieDensity + atm.ozoneAbsorption_per_m * ozoneDensity;
  return m;
}

// (1 - exp(-x)) / x, stable for small x: the integral of exp(-sigma t) over a segment divided
// by its length, so that in-scattering is integrated exactly for a piecewise-constant medium.
CUMULUS_FN Real oneMinusExpOverX(Real x) { return x < 1e-4 ? 1.0 - 0.5 * x : (1.0 - exp(-x)) / x; }
CUMULUS_FN Vec3 oneMinusExpOverX3(Vec3 x) {
  Vec3 r;
  r.x = oneMinusExpOverX(x.x);
  r.y = oneMinusExpOverX(x.y);
  r.z = oneMinusExpOverX(x.z);
  return r;
}

// ---------------------------------------------------------------- transmittance table
// Bruneton's parameterisation: u from the distance to the top boundary (rays above the horizon
// only), v from the distance to the horizon.
CUMULUS_FN Real horizonDistanceAtTop(AtmosphereParams atm) {
  return sqrt((atm.topRadius_m - atm.bottomRadius_m) * (atm.topRadius_m + atm.bottomRadius_m));
}

CUMULUS_FN Vec2 transmittanceUvFromRMu(AtmosphereParams atm, Real r, Real mu, IVec2 size) {
  Real H = horizonDistanceAtTop(atm);
  Real rho = sqrt(max((r - atm.bottomRadius_m) * (r + atm.bottomRadius_m), 0.0));
  Real d = distanceToTopBoundary(atm, r, mu);
  Real dMin = atm.topRadius_m - r;
  Real dMax = rho + H;
  Real xMu = clamp((d - dMin) / max(dMax - dMin, 1e-3), 0.0, 1.0);
  Real xR = clamp(rho / H, 0.0, 1.0);
  return Vec2(unitToTexel(xMu, size.x), unitToTexel(xR, size.y));
}

CUMULUS_FN Vec2 rMuFromTransmittanceUv(AtmosphereParams atm, Vec2 uv, IVec2 size) {
  Real xMu = texelToUnit(uv.x, size.x);
  Real xR = texelToUnit(uv.y, size.y);
  Real H = horizonDistanceAtTop(atm);
  Real rho = H * xR;
  Real r = sqrt(rho * rho + atm.bottomRadius_m * atm.bottomRadius_m);
  Real dMin = atm.topRadius_m - r;
  Real dMax = rho + H;
  Real d = dMin + xMu * (dMax - dMin);
  Real mu = d == 0.0 ? 1.0 : (H * H - rho * rho - d * d) / (2.0 * r * d);
  return Vec2(r, clampCosine(mu));
}

// Transmittance from (r, mu) to the top of the atmosphere, by the midpoint rule on steps
// spaced as t ~ s^2: a slanted ray from low altitude crosses the thin Mie layer (1.2 km scale
// height) in its first kilometres, which equal steps of d / N resolve badly (0.2 % error at 64).
CUMULUS_FN Vec3 computeTransmittanceToTop(AtmosphereParams atm, Real r, Real mu, int steps) {
  Real d = distanceToTopBoundary(atm, r, mu);
  Vec3 opticalDepth = Vec3(0.0);
  Real prev = 0.0;
  for (int i = 0; i < steps; ++i) {
    Real a = (Real(i) + 1.0) / Real(steps);
    Real next = d * a * a;
    Real t = 0.5 * (prev + next);
    opticalDepth += sampleMedium(atm, altitudeAlongRay(atm, r, mu, t)).extinction * (next - prev);
    prev = next;
  }
  return exp(-opticalDepth);
}

CUMULUS_FN Vec3 transmittanceTexel(AtmosphereParams atm, IVec2 texel, IVec2 size) {
  Vec2 uv = (Vec2(texel) + Vec2(0.5)) / Vec2(size);
  Vec2 rMu = rMuFromTransmittanceUv(atm, uv, size);
  return computeTransmittanceToTop(atm, rMu.x, rMu.y, ATMO_TRANSMITTANCE_STEPS);
}

// Bilinear filter with clamp-to-edge over a fetch function, texel centres at (i + 0.5) / size.
#define ATMO_DEFINE_BILINEAR(NAME, FETCH, SIZE)                              \
  CUMULUS_FN Vec3 NAME(Vec2 uv) {                                            \
    IVec2 size = SIZE();                                                     \
    Vec2 t = uv * Vec2(size) - Vec2(0.5);                                    \
    Vec2 t0 = floor(t);                                                      \
    Vec2 f = t - t0;                                                         \
    IVec2 i0 = clamp(IVec2(t0), IVec2(0), size - IVec2(1));                  \
    IVec2 i1 = clamp(IVec2(t0) + IVec2(1), IVec2(0), size - IVec2(1));       \
    Vec3 a = mix(FETCH(IVec2(i0.x, i0.y)), FETCH(IVec2(i1.x, i0.y)), f.x);   \
    Vec3 b = mix(FETCH(IVec2(i0.x, i1.y)), FETCH(IVec2(i1.x, i1.y)), f.x);   \
    return mix(a, b, f.y);                                                   \
  }

#ifdef ATMO_HAS_TRANSMITTANCE
ATMO_DEFINE_BILINEAR(sampleTransmittanceTable, fetchTransmittance, transmittanceSize)

// Transmittance to the top of the atmosphere (meaningful for rays above the horizon).
CUMULUS_FN Vec3 transmittanceToTop(AtmosphereParams atm, Real r, Real mu) {
  return sampleTransmittanceTable(transmittanceUvFromRMu(atm, r, mu, transmittanceSize()));
}

// Transmittance of sunlight reaching radius r with the sun at zenith cosine muSun, including
// the planet's shadow, softened over the sun's disk (the fraction of the disk above the horizon).
CUMULUS_FN Vec3 sunTransmittance(AtmosphereParams atm, Real r, Real muSun) {
  Real sinHorizon = atm.bottomRadius_m / r;
  Real cosHorizon = -sqrt(max(1.0 - sinHorizon * sinHorizon, 0.0));
  Real w = sinHorizon * atm.sunAngularRadius_rad;
  return transmittanceToTop(atm, r, muSun) * smoothstep(-w, w, muSun - cosHorizon);
}

// Transmittance between (r, mu) and the point at distance d along the ray (Bruneton's ratio of
// two table values; rayHitsGround picks the pair of rays that stay above the horizon).
CUMULUS_FN Vec3 transmittanceAlongRay(AtmosphereParams atm, Real r, Real mu, Real d, bool rayHitsGround) {
  Real rd = sqrt(max(d * d + 2.0 * r * mu * d + r * r, atm.bottomRadius_m * atm.bottomRadius_m));
  Real mud = clampCosine((r * mu + d) / rd);
  Vec3 t;
  if (rayHitsGround) t = transmittanceToTop(atm, rd, -mud) / max(transmittanceToTop(atm, r, -mu), Vec3(1e-20));
  else t = transmittanceToTop(atm, r, mu) / max(transmittanceToTop(atm, rd, mud), Vec3(1e-20));
  return min(t, Vec3(1.0));
}
#endif

// ---------------------------------------------------------------- multiple scattering table
// Hillaire (2020) section 5.5: the radiance Psi_ms that infinite orders of scattering add, per
// unit sun irradiance, assuming isotropic scattering of the light reaching a point. Indexed by
// (sun zenith cosine, altitude); the sky-irradiance table uses the same parameterisation.
// Altitude goes through Bruneton's rho = sqrt(r^2 - R^2) mapping, as in the transmittance
// table: rows then sit at altitudes growing quadratically (0, 0.4, 1.8, 4 km... for 16 rows),
// where a linear mapping (one row per 6 km) missed the low haze the clouds live in by ~10 %.
CUMULUS_FN Vec2 multiscatterUvFromRMuSun(AtmosphereParams atm, Real r, Real muSun, IVec2 size) {
  Real x = clamp(0.5 * muSun + 0.5, 0.0, 1.0);
  Real rho = sqrt(max((r - atm.bottomRadius_m) * (r + atm.bottomRadius_m), 0.0));
  Real y = clamp(rho / horizonDistanceAtTop(atm), 0.0, 1.0);
  return Vec2(unitToTexel(x, size.x), unitToTexel(y, size.y));
}

CUMULUS_FN Vec2 rMuSunFromMultiscatterUv(AtmosphereParams atm, Vec2 uv, IVec2 size) {
  Real muSun = clampCosine(2.0 * texelToUnit(uv.x, size.x) - 1.0);
  Real rho = clamp(texelToUnit(uv.y, size.y), 0.0, 1.0) * horizonDistanceAtTop(atm);
  Real r = sqrt(rho * rho + atm.bottomRadius_m * atm.bottomRadius_m);
  // Keep r off the exact boundaries, where every ray has zero length on one side.
  r = clamp(r, atm.bottomRadius_m + 1.0, atm.topRadius_m - 1.0);
  return Vec2(r, muSun);
}

// The tables indexed by sun zenith cosine put the point at (0, r, 0) and the sun in the x-y plane.
CUMULUS_FN Vec3 sunDirectionInTablePlane(Real muSun) { return Vec3(sqrt(max(1.0 - muSun * muSun, 0.0)), muSun, 0.0); }

#ifdef ATMO_HAS_TRANSMITTANCE
CUMULUS_FN Vec3 multiscatterTexel(AtmosphereParams atm, IVec2 texel, IVec2 size) {
  Vec2 uv = (Vec2(texel) + Vec2(0.5)) / Vec2(size);
  Vec2 rMuSun = rMuSunFromMultiscatterUv(atm, uv, size);
  Real r = rMuSun.x;
  Real muSun = rMuSun.y;
  Vec3 pos = Vec3(0.0, r, 0.0);
  Vec3 sunDir = sunDirectionInTablePlane(muSun);
  Vec3 secondOrder = Vec3(0.0);  // L_2nd of Hillaire's eq. 6, averaged over the sphere
  Vec3 transfer = Vec3(0.0);     // f_ms of eq. 7
  int n = ATMO_MULTISCATTER_DIRS_SQRT;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      // Stratified uniform directions over the sphere (equal-area in cos(theta)).
      Real cosTheta = 1.0 - 2.0 * (Real(j) + 0.5) / Real(n);
      Real sinTheta = sqrt(max(1.0 - cosTheta * cosTheta, 0.0));
      Real phi = 2.0 * ATMO_PI * (Real(i) + 0.5) / Real(n);
      Vec3 dir = Vec3(sinTheta * cos(phi), cosTheta, sinTheta * sin(phi));
      Real mu = cosTheta;
      bool hitsGround = rayIntersectsGround(atm, r, mu);
      Real tMax = hitsGround ? distanceToBottomBoundary(atm, r, mu) : distanceToTopBoundary(atm, r, mu);
      Real dt = tMax / Real(ATMO_MULTISCATTER_STEPS);
      Vec3 throughput = Vec3(1.0);
      Vec3 L = Vec3(0.0);
      Vec3 F = Vec3(0.0);
      for (int s = 0; s < ATMO_MULTISCATTER_STEPS; ++s) {
        Real t = (Real(s) + 0.5) * dt;
        Vec3 p = pos + dir * t;
        Real altitude = altitudeAlongRay(atm, r, mu, t);
        Real rt = atm.bottomRadius_m + altitude;
        MediumSample m = sampleMedium(atm, altitude);
        Vec3 scattering = m.rayleighScattering + m.mieScattering;
        Vec3 stepTransmittance = exp(-m.extinction * dt);
        Vec3 segment = throughput * oneMinusExpOverX3(m.extinction * dt) * dt;
        Vec3 sunT = sunTransmittance(atm, rt, dot(p, sunDir) / rt);
        L += segment * scattering * sunT * isotropicPhase();
        F += segment * scattering;
        throughput *= stepTransmittance;
      }
      if (hitsGround) {
        // Light reflected by the Lambertian ground is part of the second order, as in Hillaire.
        Vec3 p = pos + dir * tMax;
        Vec3 nrm = normalize(p);
        Real muSunGround = dot(nrm, sunDir);
        L += throughput * sunTransmittance(atm, atm.bottomRadius_m, muSunGround) * max(muSunGround, 0.0) *
             atm.groundAlbedo / ATMO_PI;
      }
      secondOrder += L;
      transfer += F;
    }
  }
  // Uniform directions: the integral over the sphere times the isotropic phase 1/(4 pi) is the mean.
  Real invCount = 1.0 / Real(n * n);
  secondOrder *= invCount;
  transfer *= invCount;
  return secondOrder / (Vec3(1.0) - transfer);  // geometric series of eq. 9
}
#endif

#ifdef ATMO_HAS_MULTISCATTER
ATMO_DEFINE_BILINEAR(sampleMultiscatterTable, fetchMultiscatter, multiscatterSize)
CUMULUS_FN Vec3 multiscatterLookup(AtmosphereParams atm, Real r, Real muSun) {
  return sampleMultiscatterTable(multiscatterUvFromRMuSun(atm, r, muSun, multiscatterSize()));
}
#endif

// ---------------------------------------------------------------- in-scattering along a ray
#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_MULTISCATTER)
struct ScatteringResult {
  Vec3 radiance;       // in-scattered radiance reaching the ray origin, W m^-2 sr^-1 nm^-1
  Vec3 transmittance;  // of the whole segment
};

// In-scattering between distances tStart and tEnd along pos + t dir, sun along sunDir: single
// scattering with the Rayleigh and Cornette-Shanks phases plus Hillaire's multiple-scattering
// term. `quadratic` spaces the steps as t ~ s^2, denser near the origin, for long paths.
CUMULUS_FN ScatteringResult integrateScattering(AtmosphereParams atm, Vec3 pos, Vec3 dir, Vec3 sunDir, Real tStart,
                                                Real tEnd, int steps, bool quadratic) {
  Real nu = dot(dir, sunDir);
  Real phaseR = rayleighPhase(nu);
  Real phaseM = cornetteShanksPhase(atm.miePhaseG, nu);
  ScatteringResult res;
  res.radiance = Vec3(0.0);
  res.transmittance = Vec3(1.0);
  Real len = tEnd - tStart;
  Real prev = tStart;
  Real r0 = length(pos);
  Real mu0 = dot(pos, dir) / r0;
  for (int s = 0; s < steps; ++s) {
    Real a = (Real(s) + 1.0) / Real(steps);
    Real next = tStart + len * (quadratic ? a * a : a);
    Real dt = next - prev;
    Real t = 0.5 * (prev + next);
    prev = next;
    Vec3 p = pos + dir * t;
    Real altitude = altitudeAlongRay(atm, r0, mu0, t);
    Real rt = atm.bottomRadius_m + altitude;
    Real muSun = dot(p, sunDir) / length(p);
    MediumSample m = sampleMedium(atm, altitude);
    Vec3 sunT = sunTransmittance(atm, rt, muSun);
    Vec3 ms = multiscatterLookup(atm, rt, muSun);
    Vec3 source = (m.rayleighScattering * phaseR + m.mieScattering * phaseM) * sunT +
                  (m.rayleighScattering + m.mieScattering) * ms;
    res.radiance += res.transmittance * source * oneMinusExpOverX3(m.extinction * dt) * dt;
    res.transmittance *= exp(-m.extinction * dt);
  }
  res.radiance *= atm.solarIrradiance;
  return res;
}

// ---------------------------------------------------------------- sky irradiance table
// Irradiance on a horizontal surface from the whole sky (not the sun's direct beam) at radius r
// with the sun at zenith cosine muSun. The quadrature runs in a frame around the sun: angle
// from the sun theta = pi s^2 (nodes crowd towards the sun), n x n nodes, weight
// cos(zenith) sin(theta) dtheta dphi, nodes below the horizon dropped. The Mie aureole (g = 0.8)
// carries much of the irradiance in a few degrees around the sun; a grid over the hemisphere
// misses it (8 x 16 nodes: 4 % low), this one is within ~0.5 % at n = 24.
CUMULUS_FN Vec3 skyIrradianceDirect(AtmosphereParams atm, Real r, Real muSun, int n) {
  Vec3 pos = Vec3(0.0, r, 0.0);
  Vec3 sunDir = sunDirectionInTablePlane(muSun);
  Vec3 a = normalize(cross(sunDir, Vec3(0.0, 0.0, 1.0)));
  Vec3 b = cross(sunDir, a);
  Vec3 sum = Vec3(0.0);
  for (int j = 0; j < n; ++j) {
    Real s = (Real(j) + 0.5) / Real(n);
    Real theta = ATMO_PI * s * s;
    Real dTheta = 2.0 * ATMO_PI * s / Real(n);
    for (int i = 0; i < n; ++i) {
      Real phi = 2.0 * ATMO_PI * (Real(i) + 0.5) / Real(n);
      Vec3 dir = sunDir * cos(theta) + (a * cos(phi) + b * sin(phi)) * sin(theta);
      Real cosZenith = dir.y;
      if (cosZenith <= 0.0) continue;
      Real weight = cosZenith * sin(theta) * dTheta * (2.0 * ATMO_PI / Real(n));
      Real tMax = distanceToBoundary(atm, r, cosZenith);
      sum += integrateScattering(atm, pos, dir, sunDir, 0.0, tMax, ATMO_IRRADIANCE_STEPS, true).radiance * weight;
    }
  }
  return sum;
}

// Same (muSun, altitude) parameterisation as the multiple-scattering table.
CUMULUS_FN Vec3 irradianceTexel(AtmosphereParams atm, IVec2 texel, IVec2 size) {
  Vec2 uv = (Vec2(texel) + Vec2(0.5)) / Vec2(size);
  Vec2 rMuSun = rMuSunFromMultiscatterUv(atm, uv, size);
  return skyIrradianceDirect(atm, rMuSun.x, rMuSun.y, ATMO_IRRADIANCE_DIRS);
}
#endif

#ifdef ATMO_HAS_IRRADIANCE
ATMO_DEFINE_BILINEAR(sampleIrradianceTable, fetchIrradiance, irradianceSize)
CUMULUS_FN Vec3 skyIrradianceLookup(AtmosphereParams atm, Real r, Real muSun) {
  return sampleIrradianceTable(multiscatterUvFromRMuSun(atm, r, muSun, irradianceSize()));
}
#endif

// ---------------------------------------------------------------- sky-view table
// Per frame, at the camera's altitude: radiance towards the camera by (azimuth from the sun in
// [0, pi], view zenith). The zenith axis is split at the horizon, sky in the upper half of the
// rows and ground in the lower, each half squeezed quadratically towards the horizon, where
// the sky changes fastest. A lookup never blends across the horizon.
CUMULUS_FN Real horizonZenithAngle(AtmosphereParams atm, Real r) {
  Real rho = sqrt(max((r - atm.bottomRadius_m) * (r + atm.bottomRadius_m), 0.0));
  return acos(clampCosine(-rho / r));
}

// Returns the view zenith angle of row coordinate v in [0, 1] (v = 0.5 is the horizon).
CUMULUS_FN Real skyViewZenithFromUnit(AtmosphereParams atm, Real r, Real v) {
  Real thetaH = horizonZenithAngle(atm, r);
  if (v >= 0.5) {
    Real a = 2.0 * v - 1.0;
    return thetaH * (1.0 - a * a);
  }
  Real a = 1.0 - 2.0 * v;
  return thetaH + (ATMO_PI - thetaH) * a * a;
}

CUMULUS_FN Real skyViewUnitFromZenith(AtmosphereParams atm, Real r, Real theta, bool hitsGround) {
  Real thetaH = horizonZenithAngle(atm, r);
  if (!hitsGround) return 0.5 + 0.5 * sqrt(clamp(1.0 - theta / thetaH, 0.0, 1.0));
  return 0.5 - 0.5 * sqrt(clamp((theta - thetaH) / (ATMO_PI - thetaH), 0.0, 1.0));
}

#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_IRRADIANCE)
// Radiance leaving the Lambertian ground at the point whose unit normal (planet frame) is nrm,
// lit by the sun's direct beam and the sky.
CUMULUS_FN Vec3 groundRadiance(AtmosphereParams atm, Vec3 nrm, Vec3 sunDir) {
  Real muSunGround = dot(nrm, sunDir);
  Vec3 irradiance = atm.solarIrradiance * sunTransmittance(atm, atm.bottomRadius_m, muSunGround) * max(muSunGround, 0.0) +
                    skyIrradianceLookup(atm, atm.bottomRadius_m, muSunGround);
  return irradiance * (atm.groundAlbedo / ATMO_PI);
}
#endif

#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_MULTISCATTER) && defined(ATMO_HAS_IRRADIANCE)
// One texel of the sky-view table for a camera at radius r with the sun at zenith cosine muSun:
// the air's in-scatter along the ray and, on the rows that look at the ground, the lit ground
// seen through that air. The ground term is as smooth in (zenith, azimuth from the sun) as the
// in-scatter (the rows crowd towards the horizon, where the distance to the ground changes
// fastest), so a pixel pays one table lookup instead of four more lookups and a transmittance
// ratio (SkyView.GroundInTheTableMatchesDirectEvaluation bounds the interpolation error).
CUMULUS_FN Vec3 skyViewTexel(AtmosphereParams atm, Real r, Real muSun, IVec2 texel, IVec2 size) {
  Real azimuth = ATMO_PI * Real(texel.x) / Real(size.x - 1);
  Real v = Real(texel.y) / Real(size.y - 1);
  bool ground = texel.y < size.y / 2;  // rows below the middle look at the ground
  Real theta = skyViewZenithFromUnit(atm, r, v);
  Real mu = cos(theta);
  Vec3 pos = Vec3(0.0, r, 0.0);
  Vec3 sunDir = sunDirectionInTablePlane(muSun);
  Real sinTheta = sqrt(max(1.0 - mu * mu, 0.0));
  Vec3 dir = Vec3(sinTheta * cos(azimuth), mu, sinTheta * sin(azimuth));
  // A ground row whose ray misses the ground by rounding (at the horizon) ends at the top.
  bool hitsGround = ground && rayIntersectsGround(atm, r, mu);
  Real tMax = hitsGround ? distanceToBottomBoundary(atm, r, mu) : distanceToTopBoundary(atm, r, mu);
  ScatteringResult air = integrateScattering(atm, pos, dir, sunDir, 0.0, tMax, ATMO_SKYVIEW_STEPS, true);
  if (!hitsGround) return air.radiance;
  return air.radiance + air.transmittance * groundRadiance(atm, normalize(pos + dir * tMax), sunDir);
}
#endif

#ifdef ATMO_HAS_SKYVIEW
// The table on both sides of the horizon for a pixel the ground covers `groundShare` of
// (pixelGroundShare), its centre at view zenith angle theta on the side hitsGround says:
// bilinear in azimuth and, within the centre's half, in zenith; the other half at its horizon row
// (the ground's last row or the sky's first, each within 2e-4 rad of the horizon). Six fetches,
// where two lookups would take eight (lavapipe pays for them at every pixel). Both halves at
// their horizon rows for a pixel the horizon crosses were 2.6 x further from a 4 x 4
// supersampled render (GoldenSky.TheHorizonMatchesASupersampledRender: 0.22 against 0.085).
struct SkySides {
  Vec3 sky;
  Vec3 ground;
  Real groundShare;
};
CUMULUS_FN SkySides skyViewSides(AtmosphereParams atm, Real r, Real theta, Real azimuth, bool hitsGround, Real groundShare) {
  IVec2 size = skyViewSize();
  Real x = clamp(azimuth / ATMO_PI, 0.0, 1.0) * Real(size.x - 1);
  Real y = skyViewUnitFromZenith(atm, r, theta, hitsGround) * Real(size.y - 1);
  int half_ = size.y / 2;
  if (hitsGround) y = min(y, Real(half_ - 1));
  else y = max(y, Real(half_));
  Real x0 = floor(x);
  Real y0 = floor(y);
  Real fx = x - x0;
  Real fy = y - y0;
  int ix0 = int(x0);
  int iy0 = int(y0);
  int ix1 = min(ix0 + 1, size.x - 1);
  int iy1 = min(iy0 + 1, size.y - 1);
  if (hitsGround) iy1 = min(iy1, half_ - 1);
  Vec3 a = mix(fetchSkyView(IVec2(ix0, iy0)), fetchSkyView(IVec2(ix1, iy0)), fx);
  Vec3 b = mix(fetchSkyView(IVec2(ix0, iy1)), fetchSkyView(IVec2(ix1, iy1)), fx);
  int otherRow = hitsGround ? half_ : half_ - 1;
  Vec3 other = mix(fetchSkyView(IVec2(ix0, otherRow)), fetchSkyView(IVec2(ix1, otherRow)), fx);
  SkySides sides;
  sides.sky = hitsGround ? other : mix(a, b, fy);
  sides.ground = hitsGround ? mix(a, b, fy) : other;
  sides.groundShare = groundShare;
  return sides;
}

// Sky-view lookup: bilinear in azimuth, and in zenith within the sky or the ground half only.
CUMULUS_FN Vec3 skyViewLookup(AtmosphereParams atm, Real r, Real mu, Real azimuth, bool hitsGround) {
  SkySides s = skyViewSides(atm, r, acos(clampCosine(mu)), azimuth, hitsGround, hitsGround ? 1.0 : 0.0);
  return hitsGround ? s.ground : s.sky;
}
#endif

// ---------------------------------------------------------------- sun disk
// Radiance of the solar disk (before atmospheric transmittance) at cosine cosToSun from its
// centre, zero outside it. Linear limb darkening I(m) = 1 - k (1 - m), m the cosine across the
// disk, normalised so that the disk delivers exactly solarIrradiance.
const Real ATMO_LIMB_DARKENING = 0.6;  // k for visible light (Allen's Astrophysical Quantities, ~0.6 at 550 nm)
CUMULUS_FN Vec3 sunDiskRadiance(AtmosphereParams atm, Real cosToSun) {
  Real cosRadius = cos(atm.sunAngularRadius_rad);
  if (cosToSun < cosRadius) return Vec3(0.0);
  Real sinRadius = sin(atm.sunAngularRadius_rad);
  Real sinToSun = sqrt(max(1.0 - cosToSun * cosToSun, 0.0));
  Real x = min(sinToSun / sinRadius, 1.0);          // 0 at the centre, 1 at the limb
  Real m = sqrt(max(1.0 - x * x, 0.0));
  Real solidAngle = 2.0 * ATMO_PI * (1.0 - cosRadius);
  // Mean of 1 - k (1 - m) over the disk (uniform in x^2) is 1 - k / 3.
  Real profile = (1.0 - ATMO_LIMB_DARKENING * (1.0 - m)) / (1.0 - ATMO_LIMB_DARKENING / 3.0);
  return atm.solarIrradiance * (profile / solidAngle);
}

// ---------------------------------------------------------------- frame helpers
CUMULUS_FN Vec3 planetPosition(AtmosphereParams atm, Vec3 world_m) {
  return world_m + Vec3(0.0, atm.bottomRadius_m, 0.0);
}

// Distance from world_m along the unit direction dir to the ground, or -1 when the ray misses it.
CUMULUS_FN Real distanceToGround(AtmosphereParams atm, Vec3 world_m, Vec3 dir) {
  Vec3 p = planetPosition(atm, world_m);
  Real r = length(p);
  Real mu = dot(p, dir) / r;
  return rayIntersectsGround(atm, r, mu) ? distanceToBottomBoundary(atm, r, mu) : -1.0;
}

// The unnormalised view ray forward + right x + up y through normalised device coordinates
// ndc (x right, y up, the image's edges at +-1): affine in ndc, so it interpolates exactly
// across the screen.
CUMULUS_FN Vec3 viewRayAtNdc(SkyFrameParams frame, Vec2 ndc) {
  return Vec3(frame.cameraForward) + Vec3(frame.cameraRight) * (ndc.x * frame.projection.x) +
         Vec3(frame.cameraUp) * (ndc.y * frame.projection.y);
}

// View direction through pixel (x, y) (row 0 at the top, pixel centres at +0.5).
CUMULUS_FN Vec3 viewDirection(SkyFrameParams frame, Vec2 pixel) {
  Vec2 ndc = Vec2(2.0 * pixel.x / frame.projection.z - 1.0, 1.0 - 2.0 * pixel.y / frame.projection.w);
  return normalize(viewRayAtNdc(frame, ndc));
}

// The share of the pixel whose centre's ray is `dir` (viewDirection) that the ground covers, for
// the camera's local vertical `up`; t is the centre's view zenith angle minus the horizon's.
// Across the pixel's square the view zenith angle is taken as linear, theta_centre + gx u + gy v
// (u, v in [-1/2, 1/2]; gx, gy its changes over one pixel across and down the image), so the
// share is the distribution function at t of the sum of two uniform variables of widths gx and
// gy: a trapezoid's, quadratic at its ends and linear between.
CUMULUS_FN Real pixelGroundShare(SkyFrameParams frame, Vec3 up, Vec3 dir, Real t) {
  // viewDirection's unnormalised ray is forward + right x + up y: dot(dir, forward) = 1 / |ray|.
  Real len = 1.0 / max(dot(dir, Vec3(frame.cameraForward)), 1e-6);
  Real mu = dot(dir, up);
  // One pixel's step of the unnormalised ray, across and down the image, and what it does to the
  // zenith angle (d theta = -d mu / sin theta; only the magnitudes matter).
  Vec3 dx = Vec3(frame.cameraRight) * (2.0 * frame.projection.x / frame.projection.z);
  Vec3 dy = Vec3(frame.cameraUp) * (-2.0 * frame.projection.y / frame.projection.w);
  Real sinTheta = sqrt(max(1.0 - mu * mu, 1e-12));
  Real gx = abs(dot(dx, up) - mu * dot(dx, dir)) / (len * sinTheta);
  Real gy = abs(dot(dy, up) - mu * dot(dy, dir)) / (len * sinTheta);
  Real a = min(gx, gy);
  Real b = max(max(gx, gy), 1e-12);
  // The distribution at -|t|, from the left end of the trapezoid's support: its rising end
  // (width a), then its flat middle.
  Real x = 0.5 * (a + b) - abs(t);
  Real below = x <= 0.0 ? 0.0 : x <= a ? x * x / max(2.0 * a * b, 1e-30) : 0.5 * a / b + (x - a) / b;
  return t >= 0.0 ? 1.0 - below : below;
}

// Azimuth between the view and the sun around the local vertical, in [0, pi].
CUMULUS_FN Real azimuthFromSun(Vec3 up, Vec3 dir, Vec3 sunDir) {
  Vec3 a = dir - up * dot(dir, up);
  Vec3 b = sunDir - up * dot(sunDir, up);
  Real la = length(a);
  Real lb = length(b);
  if (la < 1e-6 || lb < 1e-6) return 0.0;
  return acos(clampCosine(dot(a, b) / (la * lb)));
}

#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_IRRADIANCE)
struct PointLight {
  Vec3 sunTransmittance;  // fraction of the solar irradiance reaching the point (with planet shadow)
  Vec3 skyIrradiance;     // W m^-2 nm^-1 on a horizontal surface, from the sky only
};

// What the clouds are lit by: sunlight and skylight at any point of the atmosphere.
CUMULUS_FN PointLight lightAtPoint(AtmosphereParams atm, Vec3 world_m, Vec3 sunDir) {
  Vec3 p = planetPosition(atm, world_m);
  Real r = max(length(p), atm.bottomRadius_m);
  Real muSun = dot(p, sunDir) / length(p);
  PointLight l;
  l.sunTransmittance = sunTransmittance(atm, r, muSun);
  l.skyIrradiance = skyIrradianceLookup(atm, r, muSun);
  return l;
}
#endif

#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_SKYVIEW)
// Radiance reaching the camera through pixel `pixel` (its centre, row 0 at the top), on each side
// of the horizon: the sky-view table's sky half plus the sun disk, its ground half (the air, and
// the lit ground through it), and the share of the pixel the ground covers (pixelGroundShare,
// skyViewSides). The horizon, the one sharp edge of the sky, is so anti-aliased: by the pixel
// centre's side alone it drew the horizon's curve in 1-pixel steps.
CUMULUS_FN SkySides skyRadianceSides(AtmosphereParams atm, SkyFrameParams frame, Vec2 pixel) {
  Vec3 dir = viewDirection(frame, pixel);
  Vec3 cam = planetPosition(atm, Vec3(frame.cameraPosition_m));
  Real r = length(cam);
  Vec3 up = cam / r;
  Vec3 sunDir = Vec3(frame.sunDirection);
  Real mu = dot(dir, up);
  Real theta = acos(clampCosine(mu));
  Real thetaH = horizonZenithAngle(atm, r);
  SkySides s = skyViewSides(atm, r, theta, azimuthFromSun(up, dir, sunDir), theta > thetaH,
                            pixelGroundShare(frame, up, dir, theta - thetaH));
  Vec3 disk = sunDiskRadiance(atm, dot(dir, sunDir));
  // Only the few pixels on the disk pay for the transmittance lookup (along the grazing ray where
  // the pixel centre's ray meets the ground).
  if (disk.x > 0.0 && s.groundShare < 1.0) s.sky += disk * transmittanceToTop(atm, r, max(mu, cos(thetaH)));
  return s;
}

// The radiance through the whole pixel: each side by its share.
CUMULUS_FN Vec3 skyRadiance(AtmosphereParams atm, SkyFrameParams frame, Vec2 pixel) {
  SkySides s = skyRadianceSides(atm, frame, pixel);
  return mix(s.sky, s.ground, s.groundShare);
}
#endif

// ---------------------------------------------------------------- aerial perspective
// Per frame: a camera-aligned volume (screen x, screen y, distance) of in-scattered radiance
// and transmittance from the camera to each slice. Slice k holds the values at distance
// (k + 1) * maxDistance / depth; distance 0 is implicit (no air, transmittance 1).
CUMULUS_FN Real aerialSliceDistance(SkyFrameParams frame, int slice, int depth) {
  return frame.aerial.x * Real(slice + 1) / Real(depth);
}

CUMULUS_FN Vec3 aerialViewDirection(SkyFrameParams frame, IVec2 cell, IVec2 size) {
  Vec2 pixel = (Vec2(cell) + Vec2(0.5)) / Vec2(size) * Vec2(frame.projection.z, frame.projection.w);
  return viewDirection(frame, pixel);
}

#if defined(ATMO_HAS_TRANSMITTANCE) && defined(ATMO_HAS_MULTISCATTER)
// In-scattering over one slice [t0, t1] from the camera along dir, stopped at the ground.
CUMULUS_FN ScatteringResult aerialSegment(AtmosphereParams atm, SkyFrameParams frame, Vec3 dir, Real t0, Real t1) {
  Vec3 cam = planetPosition(atm, Vec3(frame.cameraPosition_m));
  Real r = length(cam);
  Real mu = dot(dir, cam / r);
  Real tLimit = distanceToBoundary(atm, r, mu);
  Real a = min(t0, tLimit);
  Real b = min(t1, tLimit);
  return integrateScattering(atm, cam, dir, Vec3(frame.sunDirection), a, b, ATMO_AERIAL_SUBSTEPS, false);
}
#endif

#ifdef ATMO_HAS_AERIAL
struct AerialSample {
  Vec3 transmittance;
  Vec3 inscatter;
};

// Where a camera-relative direction falls among the aerial-perspective volume's columns (screen
// cells): every point of a view ray projects to the same place, so a ray march finds this once.
struct AerialFootprint {
  IVec2 i0, i1;  // the 2 x 2 columns
  Vec2 f;        // bilinear weights of i1
};
CUMULUS_FN AerialFootprint aerialFootprint(SkyFrameParams frame, Vec3 v) {
  IVec3 size = aerialSize();
  Real fwd = dot(v, Vec3(frame.cameraForward));
  Vec2 ndc = Vec2(dot(v, Vec3(frame.cameraRight)) / (max(fwd, 1e-3) * frame.projection.x),
                  dot(v, Vec3(frame.cameraUp)) / (max(fwd, 1e-3) * frame.projection.y));
  Vec2 uv = Vec2(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y);
  Vec2 t = clamp(uv * Vec2(size.x, size.y) - Vec2(0.5), Vec2(0.0), Vec2(size.x - 1, size.y - 1));
  Vec2 t0 = floor(t);
  AerialFootprint fp;
  fp.f = t - t0;
  fp.i0 = IVec2(t0);
  fp.i1 = min(fp.i0 + IVec2(1), IVec2(size.x - 1, size.y - 1));
  return fp;
}

// The volume at distance dist_m along the footprint's ray, trilinear; withTransmittance false
// skips the transmittance (half the fetches) and returns it as 1.
CUMULUS_FN AerialSample aerialAlongRay(SkyFrameParams frame, AerialFootprint fp, Real dist_m, bool withTransmittance) {
  IVec3 size = aerialSize();
  Real z = dist_m / frame.aerial.x * Real(size.z) - 1.0;  // slice coordinate; -1 is the camera
  z = min(z, Real(size.z - 1));
  Real z0 = floor(z);
  Real fz = z - z0;
  int k0 = int(z0);
  int k1 = max(min(k0 + 1, size.z - 1), 0);
  AerialSample s;
  s.transmittance = Vec3(withTransmittance ? 0.0 : 1.0);
  s.inscatter = Vec3(0.0);
  for (int c = 0; c < 4; ++c) {
    IVec2 ij = IVec2(c % 2 == 0 ? fp.i0.x : fp.i1.x, c / 2 == 0 ? fp.i0.y : fp.i1.y);
    Real w = (c % 2 == 0 ? 1.0 - fp.f.x : fp.f.x) * (c / 2 == 0 ? 1.0 - fp.f.y : fp.f.y);
    // Below slice 0 interpolate towards the camera, where transmittance is 1 and in-scatter 0.
    Vec3 sa = k0 < 0 ? Vec3(0.0) : fetchAerialInscatter(IVec3(ij, k0));
    s.inscatter += w * mix(sa, fetchAerialInscatter(IVec3(ij, k1)), fz);
    if (withTransmittance) {
      Vec3 ta = k0 < 0 ? Vec3(1.0) : fetchAerialTransmittance(IVec3(ij, k0));
      s.transmittance += w * mix(ta, fetchAerialTransmittance(IVec3(ij, k1)), fz);
    }
  }
  return s;
}

// Trilinear lookup of the aerial-perspective volume for a world point seen by the camera.
CUMULUS_FN AerialSample aerialPerspectiveAt(SkyFrameParams frame, Vec3 world_m) {
  Vec3 v = world_m - Vec3(frame.cameraPosition_m);
  return aerialAlongRay(frame, aerialFootprint(frame, v), length(v), true);
}
#endif
