#include "clouds/reference.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "clouds/field.hpp"
#include "clouds/silhouette_lib.hpp"
#include "common/parallel.hpp"

namespace cumulus::clouds {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInfinity = std::numeric_limits<double>::infinity();
// A shadow ray stops adding up once the sun is this deep: e^-40 of it is below what a float holds
// next to the light of the cloud's surface.
constexpr double kOpaqueDepth = 40.0;

// One particle as the reference takes it: a homogeneous ellipsoid cut at its flat base.
struct Ellipsoid {
  glm::dvec3 centre;
  glm::dvec3 rowX, rowY, rowZ;  // its axes over their radii: a world vector in its unit-sphere frame
  double sigma;                 // extinction per m: the homogeneous medium's, or the particle density's bound
  double cut;                   // flat base at this unit-sphere y
  double cosRotation, sinRotation;  // its turn about its vertical (the reference particle's density is looked up turned back)
  uint32_t billowSeed;           // the outline's noise seed (CloudParticle column.z)
  bool billows;                  // FieldReferenceSettings::billows
  glm::dvec3 lo, hi;            // bounding box
};

// The chord [t0, t1] of o + t d through the cut ellipsoid (false: none).
bool chord(const Ellipsoid& e, glm::dvec3 o, glm::dvec3 d, double& t0, double& t1) {
  const glm::dvec3 rel = o - e.centre;
  const glm::dvec3 q(glm::dot(rel, e.rowX), glm::dot(rel, e.rowY), glm::dot(rel, e.rowZ));
  const glm::dvec3 dq(glm::dot(d, e.rowX), glm::dot(d, e.rowY), glm::dot(d, e.rowZ));
  const double a = glm::dot(dq, dq), b = glm::dot(q, dq), c = glm::dot(q, q) - 1.0;
  const double disc = b * b - a * c;
  if (disc <= 0.0) return false;
  const double root = std::sqrt(disc);
  t0 = (-b - root) / a;
  t1 = (-b + root) / a;
  if (std::abs(dq.y) > 1e-15) {
    const double tc = (e.cut - q.y) / dq.y;
    if (dq.y > 0.0) t0 = std::max(t0, tc); else t1 = std::min(t1, tc);
  } else if (q.y < e.cut) {
    return false;
  }
  return t1 > t0;
}

// The reference particle's density at world point x of particle e (0 outside its cut solid): a
// particle turned by its rotation about the vertical reads the reference at the azimuth turned
// back (odRotateUnit in shaders/lib/particle.glsl).
double densityAt(const Ellipsoid& e, const lut::DensityVolume& volume, glm::dvec3 x) {
  const glm::dvec3 rel = x - e.centre;
  const glm::dvec3 q(glm::dot(rel, e.rowX), glm::dot(rel, e.rowY), glm::dot(rel, e.rowZ));
  const double q2 = glm::dot(q, q);
  if (q2 >= 1.0 || q.y < e.cut) return 0.0;
  if (e.billows && q2 > 0.0) {
    const double n = outline::silhouetteNoise(q / std::sqrt(q2), e.billowSeed);
    if (1.0 - q2 <= outline::silhouetteTransitionStart(n, outline::SIL_SOFTNESS, 1.0) + 0.5 * outline::SIL_SOFTNESS) return 0.0;
  }
  const glm::dvec3 turned(q.x * e.cosRotation + q.z * e.sinRotation, q.y, -q.x * e.sinRotation + q.z * e.cosRotation);
  return volume.sample(turned);
}

// The particles binned in a uniform grid of cells over their bounding boxes (compressed rows).
struct Grid {
  std::vector<Ellipsoid> particles;
  glm::dvec3 lo{0.0}, hi{0.0};
  double cell = 1.0;
  glm::ivec3 n{0};
  std::vector<uint32_t> start;  // per cell, into items; one more at the end
  std::vector<uint32_t> items;

  size_t index(glm::ivec3 c) const { return (size_t(c.z) * size_t(n.y) + size_t(c.y)) * size_t(n.x) + size_t(c.x); }
  glm::ivec3 cellOf(glm::dvec3 p) const { return glm::clamp(glm::ivec3(glm::floor((p - lo) / cell)), glm::ivec3(0), n - 1); }
};

Grid buildGrid(const std::vector<lut::gpu::CloudParticle>& particles, double cell_m, bool particleDensity, bool billows) {
  Grid g;
  g.cell = cell_m;
  g.lo = glm::dvec3(kInfinity);
  g.hi = glm::dvec3(-kInfinity);
  for (const auto& p : particles) {
    if (!(p.centre_m.w > 0.0f)) continue;
    Ellipsoid e;
    e.centre = glm::dvec3(glm::vec3(p.centre_m));
    const glm::dvec3 ax(glm::vec3(p.axisX)), ay(glm::vec3(p.axisY)), az(glm::vec3(p.axisZ));
    const glm::dvec3 r(p.axisX.w, p.axisY.w, p.axisZ.w);
    e.rowX = ax / r.x;
    e.rowY = ay / r.y;
    e.rowZ = az / r.z;
    // The particle density is at most 1: its extinction bounds the medium's (delta tracking).
    e.sigma = double(p.centre_m.w) * (particleDensity ? 1.0 : kMeanChordDensity);
    e.cut = p.extra.y;
    e.cosRotation = std::cos(double(p.extra.x));
    e.sinRotation = std::sin(double(p.extra.x));
    e.billowSeed = uint32_t(p.column.z);
    e.billows = billows;
    // The ellipsoid's support along each world axis (its flat base only shrinks it).
    glm::dvec3 half;
    for (int c = 0; c < 3; ++c) half[c] = std::sqrt(glm::dot(glm::dvec3(ax[c], ay[c], az[c]) * r, glm::dvec3(ax[c], ay[c], az[c]) * r));
    e.lo = e.centre - half;
    e.hi = e.centre + half;
    g.lo = glm::min(g.lo, e.lo);
    g.hi = glm::max(g.hi, e.hi);
    g.particles.push_back(e);
  }
  if (g.particles.empty()) return g;
  g.n = glm::max(glm::ivec3(glm::ceil((g.hi - g.lo) / cell_m)), glm::ivec3(1));
  const size_t cells = size_t(g.n.x) * size_t(g.n.y) * size_t(g.n.z);
  std::vector<uint32_t> count(cells + 1, 0);
  auto forCells = [&](const Ellipsoid& e, auto fn) {
    const glm::ivec3 a = g.cellOf(e.lo), b = g.cellOf(e.hi);
    for (int z = a.z; z <= b.z; ++z)
      for (int y = a.y; y <= b.y; ++y)
        for (int x = a.x; x <= b.x; ++x) fn(g.index({x, y, z}));
  };
  for (const auto& e : g.particles) forCells(e, [&](size_t c) { ++count[c + 1]; });
  for (size_t c = 0; c < cells; ++c) count[c + 1] += count[c];
  g.start = count;
  g.items.resize(count[cells]);
  for (uint32_t i = 0; i < g.particles.size(); ++i) forCells(g.particles[i], [&](size_t c) { g.items[count[c]++] = i; });
  return g;
}

// Visits the cells the ray o + t d (unit d) crosses for t in [0, tMax), in order, as
// visit(cell index, t entering, t leaving); visit returns false to stop.
template <class Visit>
void traverse(const Grid& g, glm::dvec3 o, glm::dvec3 d, Visit visit) {
  if (g.particles.empty()) return;
  // Clip to the grid's box.
  double tIn = 0.0, tOut = kInfinity;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (o[a] < g.lo[a] || o[a] > g.hi[a]) return;
      continue;
    }
    double t0 = (g.lo[a] - o[a]) / d[a], t1 = (g.hi[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    tIn = std::max(tIn, t0);
    tOut = std::min(tOut, t1);
  }
  if (tIn >= tOut) return;
  glm::ivec3 c = g.cellOf(o + d * tIn);
  glm::ivec3 step;
  glm::dvec3 tNext, tDelta;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 0.0) {
      step[a] = 1;
      tNext[a] = (g.lo[a] + (c[a] + 1) * g.cell - o[a]) / d[a];
      tDelta[a] = g.cell / d[a];
    } else if (d[a] < 0.0) {
      step[a] = -1;
      tNext[a] = (g.lo[a] + c[a] * g.cell - o[a]) / d[a];
      tDelta[a] = -g.cell / d[a];
    } else {
      step[a] = 0;
      tNext[a] = kInfinity;
      tDelta[a] = kInfinity;
    }
  }
  double t = tIn;
  while (t < tOut) {
    const int a = tNext.x < tNext.y ? (tNext.x < tNext.z ? 0 : 2) : (tNext.y < tNext.z ? 1 : 2);
    const double leave = std::min(tNext[a], tOut);
    if (leave > t && !visit(g.index(c), t, leave)) return;
    t = leave;
    c[a] += step[a];
    if (c[a] < 0 || c[a] >= g.n[a]) return;
    tNext[a] += tDelta[a];
  }
}

// The optical depth of the field along o + t d, t in [0, inf), up to kOpaqueDepth.
double opticalDepth(const Grid& g, glm::dvec3 o, glm::dvec3 d) {
  double tau = 0.0;
  traverse(g, o, d, [&](size_t c, double t0, double t1) {
    for (uint32_t k = g.start[c]; k < g.start[c + 1]; ++k) {
      double a, b;
      if (!chord(g.particles[g.items[k]], o, d, a, b)) continue;
      a = std::max(a, t0);
      b = std::min(b, t1);
      if (b > a) tau += g.particles[g.items[k]].sigma * (b - a);
    }
    return tau < kOpaqueDepth;
  });
  return tau;
}

// Where along o + t d the field's optical depth reaches `target` (inf: it does not).
double freeFlight(const Grid& g, glm::dvec3 o, glm::dvec3 d, double target) {
  double tau = 0.0, hit = kInfinity;
  thread_local std::vector<std::pair<double, double>> events;  // (t, change of extinction)
  traverse(g, o, d, [&](size_t c, double t0, double t1) {
    events.clear();
    for (uint32_t k = g.start[c]; k < g.start[c + 1]; ++k) {
      const Ellipsoid& e = g.particles[g.items[k]];
      double a, b;
      if (!chord(e, o, d, a, b)) continue;
      a = std::max(a, t0);
      b = std::min(b, t1);
      if (b <= a) continue;
      events.push_back({a, e.sigma});
      events.push_back({b, -e.sigma});
    }
    if (events.empty()) return true;
    std::sort(events.begin(), events.end());
    double sigma = 0.0, at = events.front().first;
    for (const auto& [t, change] : events) {
      if (sigma > 0.0 && t > at) {
        const double segment = sigma * (t - at);
        if (tau + segment >= target) {
          hit = at + (target - tau) / sigma;
          return false;
        }
        tau += segment;
      }
      sigma = std::max(sigma + change, 0.0);
      at = t;
    }
    return true;
  });
  return hit;
}

// The extinction at x (sigma) and its bound there (the majorant freeFlight samples), over the
// particles whose cut solids hold x.
void extinctionAt(const Grid& g, const lut::DensityVolume& volume, glm::dvec3 x, double& sigma, double& bound) {
  sigma = 0.0;
  bound = 0.0;
  const size_t c = g.index(g.cellOf(x));
  for (uint32_t k = g.start[c]; k < g.start[c + 1]; ++k) {
    const Ellipsoid& e = g.particles[g.items[k]];
    const glm::dvec3 rel = x - e.centre;
    const glm::dvec3 q(glm::dot(rel, e.rowX), glm::dot(rel, e.rowY), glm::dot(rel, e.rowZ));
    if (glm::dot(q, q) >= 1.0 || q.y < e.cut) continue;
    bound += e.sigma;
    sigma += e.sigma * densityAt(e, volume, x);
  }
}

double henyeyGreenstein(double g, double cosTheta) {
  const double denom = 1.0 + g * g - 2.0 * g * cosTheta;
  return (1.0 - g * g) / (4.0 * kPi * denom * std::sqrt(denom));
}

// A direction scattered from d with Henyey-Greenstein asymmetry g.
glm::dvec3 sampleHenyeyGreenstein(glm::dvec3 d, double g, double u1, double u2) {
  double cosTheta;
  if (std::abs(g) < 1e-6) {
    cosTheta = 1.0 - 2.0 * u1;
  } else {
    const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u1);
    cosTheta = (1.0 + g * g - s * s) / (2.0 * g);
  }
  cosTheta = std::clamp(cosTheta, -1.0, 1.0);
  const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
  const double phi = 2.0 * kPi * u2;
  const glm::dvec3 t1 = glm::normalize(std::abs(d.x) < 0.9 ? glm::cross(d, glm::dvec3(1, 0, 0)) : glm::cross(d, glm::dvec3(0, 1, 0)));
  const glm::dvec3 t2 = glm::cross(d, t1);
  return glm::normalize(d * cosTheta + (t1 * std::cos(phi) + t2 * std::sin(phi)) * sinTheta);
}

// splitmix64's finaliser: a 64-bit mix (the seeds of the pixel samples' sequences).
uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// splitmix64: a seeded sequence per pixel sample.
struct Random {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
};

// Where a ray from o along d scatters (inf: it leaves the field): free flights through the bound
// of the extinction, each kept with the share of it that the medium has there (delta tracking).
template <class Rng>
double scatterDistance(const Grid& g, const lut::DensityVolume* volume, glm::dvec3 o, glm::dvec3 d, Rng& rng) {
  double travelled = 0.0;
  for (;;) {
    const double t = freeFlight(g, o, d, -std::log(1.0 - rng.uniform()));
    if (!std::isfinite(t)) return t;
    travelled += t;
    if (!volume) return travelled;
    o += d * t;
    double sigma, bound;
    extinctionAt(g, *volume, o, sigma, bound);
    if (rng.uniform() * bound < sigma) return travelled;
  }
}

// The sun's transmittance from o: exact in the homogeneous medium; ratio tracking through the
// bound in the particle density, with Russian roulette once it is under 5 %.
template <class Rng>
double sunTransmittance(const Grid& g, const lut::DensityVolume* volume, glm::dvec3 o, glm::dvec3 toSun, Rng& rng) {
  if (!volume) return std::exp(-opticalDepth(g, o, toSun));
  constexpr double kRoulette = 0.05;
  double transmittance = 1.0;
  for (;;) {
    const double t = freeFlight(g, o, toSun, -std::log(1.0 - rng.uniform()));
    if (!std::isfinite(t)) return transmittance;
    o += toSun * t;
    double sigma, bound;
    extinctionAt(g, *volume, o, sigma, bound);
    if (bound > 0.0) transmittance *= 1.0 - std::min(sigma / bound, 1.0);
    if (transmittance < kRoulette) {
      if (rng.uniform() * kRoulette >= transmittance) return 0.0;
      transmittance = kRoulette;
    }
  }
}

}  // namespace

FieldReferenceImage renderFieldReference(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                         const FieldReferenceView& view, const FieldReferenceSettings& s,
                                         const std::function<void(int rowsDone)>& progress) {
  FieldReferenceImage img;
  img.width = view.width;
  img.height = view.height;
  img.single.assign(size_t(view.width) * size_t(view.height), 0.0f);
  img.multiple.assign(img.single.size(), 0.0f);
  const Grid grid = buildGrid(particles, s.cellSize_m, s.density != nullptr, s.billows && s.density != nullptr);
  toSun = glm::normalize(toSun);
  std::atomic<uint64_t> paths{0}, truncated{0}, scatterings{0};
  std::atomic<int> rowsDone{0};
  parallelFor(view.height, [&](int y) {
    uint64_t rowPaths = 0, rowTruncated = 0, rowScatterings = 0;
    for (int x = 0; x < view.width; ++x) {
      const size_t pixel = size_t(y) * size_t(view.width) + size_t(x);
      double single = 0.0, multiple = 0.0;
      for (int i = 0; i < s.samplesPerPixel; ++i) {
        // Each sample's start hashed from (seed, pixel, sample): combined linearly with the
        // sequence's own increment, neighbouring pixels' sequences were the same one shifted by a
        // draw for some seeds.
        Random rng{mix64(mix64(mix64(s.seed + 0x9E3779B97F4A7C15ull) ^ uint64_t(pixel)) ^ uint64_t(i))};
        const double px = 2.0 * (x + rng.uniform()) / view.width - 1.0, py = 1.0 - 2.0 * (y + rng.uniform()) / view.height;
        glm::dvec3 d = glm::normalize(view.forward + view.right * (view.tanHalfX * px) + view.up * (view.tanHalfY * py));
        glm::dvec3 o(0.0);
        ++rowPaths;
        for (int k = 0;; ++k) {
          if (k >= s.maxScatterings) {
            ++rowTruncated;
            break;
          }
          const double t = scatterDistance(grid, s.density, o, d, rng);
          if (!std::isfinite(t)) break;
          o += d * t;
          ++rowScatterings;
          // The sun, scattered here for the first time (gSun), towards the path's previous vertex.
          const double sun = sunTransmittance(grid, s.density, o, toSun, rng) * henyeyGreenstein(s.gSun, glm::dot(toSun, d));
          (k == 0 ? single : multiple) += sun;
          d = sampleHenyeyGreenstein(d, s.gGather, rng.uniform(), rng.uniform());
        }
      }
      img.single[pixel] = float(single / s.samplesPerPixel);
      img.multiple[pixel] = float(multiple / s.samplesPerPixel);
    }
    paths += rowPaths;
    truncated += rowTruncated;
    scatterings += rowScatterings;
    const int done = ++rowsDone;
    if (progress) progress(done);
  });
  img.particles = grid.particles.size();
  img.paths = paths;
  img.truncatedPaths = truncated;
  img.scatterings = scatterings;
  return img;
}

}  // namespace cumulus::clouds
