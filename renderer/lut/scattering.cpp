#include "lut/scattering.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "lut/particle_lib.hpp"

namespace cumulus::lut {
namespace {

using glm::dvec3;
constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Distance from p (inside the unit sphere) along unit d to the surface.
double exitDistance(const dvec3& p, const dvec3& d) {
  const double b = glm::dot(p, d), c = glm::dot(p, p) - 1.0;
  return std::max(0.0, -b + std::sqrt(std::max(b * b - c, 0.0)));
}

// The grid of global directions: zenith from +Z crowded towards -Z (theta = pi (1 - (1 - v)^2)),
// where the sunlight's forward peak is (HG g = 0.9 is ~6 degrees wide), azimuth uniform in [0, pi].
struct DirectionGrid {
  int nt = 0, np = 0;
  std::vector<double> theta, phi, weight;  // weight: solid angle of one of the mirror pair
  std::vector<dvec3> dir;                  // index k * np + l
  std::vector<dvec3> mirror;               // (x, -y, z)
  DirectionGrid(int nTheta, int nPhi) : nt(nTheta), np(nPhi) {
    for (int k = 0; k < nt; ++k) {
      const double v = (k + 0.5) / nt, dv = 1.0 / nt;
      theta.push_back(kPi * (1.0 - (1.0 - v) * (1.0 - v)));
      // |d theta / dv| dv, times the sin of the zenith: the solid angle per azimuth radian.
      weight.push_back(std::sin(theta.back()) * 2.0 * kPi * (1.0 - v) * dv * (kPi / np));
    }
    for (int l = 0; l < np; ++l) phi.push_back(kPi * (l + 0.5) / np);
    for (int k = 0; k < nt; ++k)
      for (int l = 0; l < np; ++l) {
        const double s = std::sin(theta[size_t(k)]);
        dir.push_back({s * std::cos(phi[size_t(l)]), s * std::sin(phi[size_t(l)]), std::cos(theta[size_t(k)])});
        mirror.push_back({dir.back().x, -dir.back().y, dir.back().z});
      }
  }
  int count() const { return nt * np; }
  // Continuous zenith index of theta (inverse of the mapping), in texel space.
  double thetaIndex(double t) const { return (1.0 - std::sqrt(std::max(0.0, 1.0 - t / kPi))) * nt - 0.5; }
};

// A field over (radius, zenith of the point from +Z, direction): points in the x-z half plane
// (azimuth 0), radius nodes crowded towards the surface (r = 1 - (1 - u)^2) where thick spheres
// scatter most, zenith nodes uniform in cos(zenith) with the poles included (so a lookup needs
// no acos).
struct Field {
  int nr, nx, nd;
  const DirectionGrid* grid;
  std::vector<float> v;
  Field(int nR, int nX, const DirectionGrid& g) : nr(nR), nx(nX), nd(g.count()), grid(&g), v(size_t(nR) * nX * nd, 0.0f) {}
  double radius(int i) const {
    const double u = double(i) / (nr - 1);
    return 1.0 - (1.0 - u) * (1.0 - u);
  }
  double cosZenith(int j) const { return 1.0 - 2.0 * j / (nx - 1); }
  float* at(int i, int j) { return &v[(size_t(i) * nx + j) * nd]; }
  const float* at(int i, int j) const { return &v[(size_t(i) * nx + j) * nd]; }

  // Value at point p for the global direction of grid zenith row k and azimuth phiOmega
  // (radians, any value): the point is rotated about Z into the x-z plane, which shifts the
  // direction's azimuth by the point's azimuth and leaves its zenith alone.
  double sample(const dvec3& p, int k, double phiOmega) const {
    const double r = std::min(glm::length(p), 1.0);
    const double cosZ = r > 1e-12 ? std::clamp(p.z / r, -1.0, 1.0) : 1.0;
    const double az = double(std::atan2(float(p.y), float(p.x)));  // float: ~1e-7 rad, far below a texel
    // Direction azimuth relative to the point, folded into [0, pi] by the mirror symmetry.
    double rel = std::fmod(phiOmega - az, 2.0 * kPi);
    if (rel < 0) rel += 2.0 * kPi;
    if (rel > kPi) rel = 2.0 * kPi - rel;
    const double ti = (1.0 - std::sqrt(std::max(0.0, 1.0 - r))) * (nr - 1);
    const double tj = (1.0 - cosZ) * 0.5 * (nx - 1);
    const double tl = rel / kPi * grid->np - 0.5;
    const int i0 = std::min(int(ti), nr - 2), j0 = std::min(int(tj), nx - 2);
    const double fi = ti - i0, fj = tj - j0;
    // Azimuth: texel centres at (l + 0.5) pi / np; beyond the first and last, the mirror
    // symmetry makes the neighbour the same texel.
    int l0 = int(std::floor(tl));
    const double fl = tl - l0;
    int l1 = l0 + 1;
    if (l0 < 0) l0 = 0;
    if (l1 > grid->np - 1) l1 = grid->np - 1;
    const size_t o0 = size_t(k) * grid->np + size_t(l0), o1 = size_t(k) * grid->np + size_t(l1);
    auto dirLerp = [&](const float* cell) { return cell[o0] + (cell[o1] - cell[o0]) * fl; };
    const double a = dirLerp(at(i0, j0)) * (1 - fj) + dirLerp(at(i0, j0 + 1)) * fj;
    const double b = dirLerp(at(i0 + 1, j0)) * (1 - fj) + dirLerp(at(i0 + 1, j0 + 1)) * fj;
    return a * (1 - fi) + b * fi;
  }

  // Value for an arbitrary global direction: linear between the two zenith rows around it.
  double sampleDirection(const dvec3& p, const dvec3& omega) const {
    const double t = grid->thetaIndex(std::acos(std::clamp(omega.z, -1.0, 1.0)));
    const double phiOmega = std::atan2(omega.y, omega.x);
    const int k0 = std::clamp(int(std::floor(t)), 0, grid->nt - 1), k1 = std::min(k0 + 1, grid->nt - 1);
    const double f = std::clamp(t - std::floor(t), 0.0, 1.0);
    if (t <= 0.0) return sample(p, 0, phiOmega);
    if (t >= grid->nt - 1) return sample(p, grid->nt - 1, phiOmega);
    return sample(p, k0, phiOmega) * (1 - f) + sample(p, k1, phiOmega) * f;
  }
};

// Integral of exp(-sigma t) * source(t) over [0, d], source piecewise constant on `steps`
// quadratically spaced segments (dense near t = 0, where exp(-sigma t) weighs most).
template <class Source>
double transportIntegral(double sigma, double d, int steps, Source source) {
  double sum = 0.0, prev = 0.0, ePrev = 1.0;
  for (int s = 0; s < steps; ++s) {
    const double a = double(s + 1) / steps;
    const double next = d * a * a;
    const double eNext = std::exp(-sigma * next);
    sum += source(0.5 * (prev + next)) * (ePrev - eNext) / sigma;
    prev = next;
    ePrev = eNext;
  }
  return sum;
}

// Transmittance of sunlight (from +Z) to point p.
double sunTransmittance(double sigma, const dvec3& p) { return std::exp(-sigma * exitDistance(p, dvec3(0, 0, 1))); }


void computeLevel(const ScatteringSettings& s, const DirectionGrid& grid, const std::vector<float>& gatherMatrix,
                  int level, ScatteringLuts& out, ScatteringReport::Level& rep) {
  const auto levelStart = Clock::now();
  const double sigma = s.minOpticalRadius * std::pow(2.0, level);
  rep.opticalRadius = sigma;
  const int nd = grid.count();
  Field L(s.fieldRadius, s.fieldZenith, grid), S(s.fieldRadius, s.fieldZenith, grid), Ssum(s.fieldRadius, s.fieldZenith, grid);
  auto point = [&](int i, int j) {
    const double r = L.radius(i), c = L.cosZenith(j);
    return dvec3(r * std::sqrt(std::max(0.0, 1.0 - c * c)), 0.0, r * c);
  };
  const dvec3 sunTravel(0.0, 0.0, -1.0);
  // Order 1 radiance on the grid, with the exact phase of sunlight.
  for (int i = 0; i < L.nr; ++i)
    for (int j = 0; j < L.nx; ++j) {
      const dvec3 x = point(i, j);
      float* cell = L.at(i, j);
      for (int a = 0; a < nd; ++a)
        cell[a] = float(phase(s.phase, s.gSun, glm::dot(sunTravel, grid.dir[size_t(a)])) *
                        singleScatteringNoPhase(sigma, x, grid.dir[size_t(a)], s.singleScatteringSteps));
    }
  // Power of a source field: sum over cells of |value| x solid angle x volume element.
  auto power = [&](const Field& f) {
    double p = 0.0;
    for (int i = 0; i < f.nr; ++i)
      for (int j = 0; j < f.nx; ++j) {
        const double r = f.radius(i), vol = r * r + 1e-6;  // nodes are uniform in cos(zenith): no sin factor
        const float* c = f.at(i, j);
        for (int a = 0; a < nd; ++a) p += std::abs(c[a]) * grid.weight[size_t(a / grid.np)] * vol;
      }
    return p;
  };
  double previousPower = 0.0, previousRatio = 0.0, totalPower = 0.0;
  constexpr double kNegligibleOrder = 1e-5;
  for (int order = 2; order <= s.maxOrders; ++order) {
    const auto t0 = Clock::now();
    // Gather: S(x, w) = sigma * sum_b M[w][b] L(x, b).
    for (int i = 0; i < L.nr; ++i)
      for (int j = 0; j < L.nx; ++j) {
        const float* l = L.at(i, j);
        float* src = S.at(i, j);
        for (int a = 0; a < nd; ++a) {
          const float* row = &gatherMatrix[size_t(a) * nd];
          float acc = 0.0f;
          for (int b = 0; b < nd; ++b) acc += row[b] * l[b];
          src[a] = float(sigma) * acc;
        }
      }
    for (size_t q = 0; q < S.v.size(); ++q) Ssum.v[q] += S.v[q];
    const double p = power(S);
    rep.orderPower.push_back(p);
    const double ratio = previousPower > 0 ? p / previousPower : 0.0;
    previousPower = p;
    totalPower += p;
    // Orders whose source carries less than kNegligibleOrder of all so far change nothing that
    // float16 can hold; stop (the thin levels get there after a few orders).
    if (p < kNegligibleOrder * totalPower) {
      rep.order_ms.push_back(msSince(t0));
      previousRatio = 0.0;  // and no tail
      break;
    }
    // Transport for the next order (not needed after the last one).
    if (order < s.maxOrders) {
      for (int i = 0; i < L.nr; ++i)
        for (int j = 0; j < L.nx; ++j) {
          const dvec3 x = point(i, j);
          float* cell = L.at(i, j);
          for (int k = 0; k < grid.nt; ++k)
            for (int l = 0; l < grid.np; ++l) {
              const dvec3& w = grid.dir[size_t(k * grid.np + l)];
              const double d = exitDistance(x, -w);
              const double phiW = grid.phi[size_t(l)];
              cell[k * grid.np + l] =
                  d <= 0.0 ? 0.0f
                           : float(transportIntegral(sigma, d, s.transportSteps,
                                                     [&](double t) { return S.sample(x - w * t, k, phiW); }));
            }
        }
    }
    rep.order_ms.push_back(msSince(t0));
    previousRatio = ratio;
  }
  // Geometric tail of the orders not computed.
  if (s.extrapolateTail && previousRatio > 0.0 && previousRatio < 1.0) {
    // The last measured ratio. For thick spheres it is still rising at the last order (light
    // diffusing to the dark side needs hundreds of orders), so the tail is an underestimate
    // there: measured by MultipleScattering.TailExtrapolationMatchesBruteForce. (Aitken's
    // delta-squared limit of the ratios overshot: 18 % total error instead of 14 %.)
    const double q = previousRatio;
    rep.tailRatio = q;
    const float k = float(q / (1.0 - q));
    for (size_t i = 0; i < S.v.size(); ++i) Ssum.v[i] += k * S.v[i];
  }
  // The LUT texels: single scattering exactly, multiple scattering by one transport of the sum.
  const glm::ivec4 n = out.size;
  for (int vz = 0; vz < n.z; ++vz)
    for (int va = 0; va < n.y; ++va)
      for (int sz = 0; sz < n.x; ++sz) {
        const ref::ScatRay g = ref::scatTexelRay(glm::ivec4(sz, va, vz, 0), n);
        const dvec3 omega = -g.view;  // light leaving towards the camera
        out.single[out.index(sz, va, vz, level)] = float(singleScatteringNoPhase(sigma, g.start, omega, s.singleScatteringSteps));
        const double d = exitDistance(g.start, g.view);
        out.multiple[out.index(sz, va, vz, level)] = float(transportIntegral(
            sigma, d, s.transportSteps, [&](double t) { return Ssum.sampleDirection(g.start + g.view * t, omega); }));
      }
  rep.total_ms = msSince(levelStart);
}

}  // namespace

double singleScatteringNoPhase(double sigma, const dvec3& x, const dvec3& omega, int steps) {
  const double d = exitDistance(x, -omega);
  if (d <= 0.0) return 0.0;
  return transportIntegral(sigma, d, steps, [&](double t) { return sigma * sunTransmittance(sigma, x - omega * t); });
}

glm::dvec2 ScatteringLuts::interpolate(glm::dvec3 unit, double level) const {
  const glm::dvec3 t = glm::clamp(unit * glm::dvec3(size.x, size.y, size.z) - 0.5, glm::dvec3(0.0),
                                  glm::dvec3(size.x - 1, size.y - 1, size.z - 1));
  const double tl = std::clamp(level, 0.0, double(size.w - 1));
  const int x0 = int(t.x), y0 = int(t.y), z0 = int(t.z), l0 = int(tl);
  const double fx = t.x - x0, fy = t.y - y0, fz = t.z - z0, fl = tl - l0;
  glm::dvec2 sum(0.0);
  for (int c = 0; c < 16; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1, dl = (c >> 3) & 1;
    const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz) * (dl ? fl : 1 - fl);
    if (w == 0.0) continue;
    const size_t i = index(std::min(x0 + dx, size.x - 1), std::min(y0 + dy, size.y - 1), std::min(z0 + dz, size.z - 1),
                           std::min(l0 + dl, size.w - 1));
    sum += w * glm::dvec2(single[i], multiple[i]);
  }
  const double thin = level < 0.0 ? std::exp2(level) : 1.0;
  return {sum.x * thin, sum.y * thin * thin};
}

const char* toString(PhaseModel m) { return m == PhaseModel::CornetteShanks ? "cornette-shanks" : "henyey-greenstein"; }

double phase(PhaseModel m, double g, double cosTheta) {
  return m == PhaseModel::CornetteShanks ? ref::cornetteShanks(g, cosTheta) : ref::henyeyGreenstein(g, cosTheta);
}

ScatteringLuts computeScattering(const ScatteringSettings& s) {
  const auto start = Clock::now();
  ScatteringLuts out;
  out.size = s.lutSize;
  out.minOpticalRadius = s.minOpticalRadius;
  const size_t n = size_t(s.lutSize.x) * s.lutSize.y * s.lutSize.z * s.lutSize.w;
  out.single.assign(n, 0.0f);
  out.multiple.assign(n, 0.0f);
  out.report.levels.resize(size_t(s.lutSize.w));

  // The gather matrix, shared by every point and level: M[a][b] = s_a s_b K[a][b] w_b with the
  // symmetric kernel K[a][b] = p(w_a . w_b) + p(w_a . w_b') (w_b' the mirror image of w_b) and
  // w_b the solid angle of node b. The scales s solve sum_b M[a][b] = 1 for every a (a
  // symmetric Sinkhorn iteration); by the symmetry of K the weighted columns then also sum to
  // their weight, sum_a w_a M[a][b] = w_b, which is energy conservation. Scaling rows alone
  // (isotropy preserved, energy not) put 16-28 % too much light out of the sphere.
  const DirectionGrid grid(s.dirZenith, s.dirAzimuth);
  const int nd = grid.count();
  std::vector<double> kernel(size_t(nd) * nd), scale(size_t(nd), 1.0);
  for (int a = 0; a < nd; ++a)
    for (int b = 0; b < nd; ++b)
      kernel[size_t(a) * nd + b] = phase(s.phase, s.gGather, glm::dot(grid.dir[size_t(a)], grid.dir[size_t(b)])) +
                                   phase(s.phase, s.gGather, glm::dot(grid.dir[size_t(a)], grid.mirror[size_t(b)]));
  auto rowSum = [&](int a) {
    double r = 0.0;
    for (int b = 0; b < nd; ++b) r += scale[size_t(b)] * kernel[size_t(a) * nd + b] * grid.weight[size_t(b / grid.np)];
    return scale[size_t(a)] * r;
  };
  for (int iteration = 0; iteration < 200; ++iteration) {
    double worst = 0.0;
    std::vector<double> next(scale);
    for (int a = 0; a < nd; ++a) {
      const double r = rowSum(a);
      worst = std::max(worst, std::abs(r - 1.0));
      next[size_t(a)] = scale[size_t(a)] / std::sqrt(r);
    }
    scale = next;
    if (worst < 1e-7) break;
  }
  std::vector<float> matrix(size_t(nd) * nd);
  for (int a = 0; a < nd; ++a)
    for (int b = 0; b < nd; ++b)
      matrix[size_t(a) * nd + b] = float(scale[size_t(a)] * scale[size_t(b)] * kernel[size_t(a) * nd + b] *
                                         grid.weight[size_t(b / grid.np)]);

  // Levels are independent: one worker per core takes the next level, thickest first (they
  // take longest), so both cores finish together.
  std::atomic<int> next{0};
  const unsigned workers = std::max(1u, std::min(std::thread::hardware_concurrency(), unsigned(s.lutSize.w)));
  std::vector<std::thread> threads;
  for (unsigned w = 0; w < workers; ++w)
    threads.emplace_back([&] {
      for (int i; (i = next.fetch_add(1)) < s.lutSize.w;) {
        const int level = s.lutSize.w - 1 - i;
        computeLevel(s, grid, matrix, level, out, out.report.levels[size_t(level)]);
      }
    });
  for (auto& t : threads) t.join();
  out.report.wall_ms = msSince(start);
  return out;
}

}  // namespace cumulus::lut
