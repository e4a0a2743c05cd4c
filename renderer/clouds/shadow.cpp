#include "clouds/shadow.hpp"

#include <algorithm>
#include <cmath>

#include "clouds/field.hpp"
#include "clouds/sun_depth_lib.hpp"
#include "common/parallel.hpp"

namespace cumulus::clouds {

void lightSpaceAxes(glm::dvec3 toSun, glm::dvec3* axisU, glm::dvec3* axisV) {
  const glm::dvec3 helper = std::abs(toSun.y) < 0.99 ? glm::dvec3(0.0, 1.0, 0.0) : glm::dvec3(1.0, 0.0, 0.0);
  *axisU = glm::normalize(glm::cross(helper, toSun));
  *axisV = glm::cross(toSun, *axisU);
}

namespace {
// `size` texels of `texel_m` centred on the camera, snapped to world multiples of the texel (so
// the grid does not shimmer as the camera moves), the corner expressed camera-relative.
LightSpaceGrid lightGrid(glm::dvec3 toSun, glm::dvec3 cam, int size, double texel_m) {
  LightSpaceGrid g;
  g.size = size;
  g.texel_m = texel_m;
  lightSpaceAxes(toSun, &g.axisU, &g.axisV);
  const glm::dvec2 camUV(glm::dot(cam, g.axisU), glm::dot(cam, g.axisV));
  const glm::dvec2 cornerWorld = (glm::floor(camUV / texel_m) - double(size / 2)) * texel_m;
  g.origin_m = cornerWorld - camUV;
  return g;
}

// Every texel of rows [rowBegin, rowEnd) whose sun ray may cross one of the particles, particle
// by particle in their order: visit(p, x, y, q, dq) with q the ray's point at coordinate 0 and dq
// the sun direction (per metre), both in p's unit-sphere frame.
template <class Visit>
void forEachFootprintTexel(const std::vector<lut::gpu::CloudParticle>& particles, const LightSpaceGrid& g, glm::dvec3 toSun,
                           int rowBegin, int rowEnd, Visit&& visit) {
  const int size = g.size;
  const double texel_m = g.texel_m;
  for (const auto& p : particles) {
    const glm::dvec3 c(glm::vec3(p.centre_m));
    const glm::dvec3 axes[3] = {glm::dvec3(glm::vec3(p.axisX)), glm::dvec3(glm::vec3(p.axisY)), glm::dvec3(glm::vec3(p.axisZ))};
    const double radii[3] = {p.axisX.w, p.axisY.w, p.axisZ.w};
    // The ellipsoid's extent along u and v (its support, sundepth::sunGridExtent), which bounds its
    // shadow on the grid; for the flattened particles about half the texels of a square of the
    // largest radius. The margin: the axes are float, orthonormal to ~1e-7.
    const glm::dvec2 extent =
        sundepth::sunGridExtent(g.axisU, g.axisV, axes[0], axes[1], axes[2], glm::dvec3(radii[0], radii[1], radii[2])) * (1.0 + 1e-6) + 1e-3;
    const glm::dvec2 cuv(glm::dot(c, g.axisU), glm::dot(c, g.axisV));
    const glm::ivec2 lo = glm::ivec2(glm::floor((cuv - extent - g.origin_m) / texel_m));
    const glm::ivec2 hi = glm::ivec2(glm::floor((cuv + extent - g.origin_m) / texel_m));
    if (hi.x < 0 || hi.y < rowBegin || lo.x >= size || lo.y >= rowEnd) continue;
    glm::dvec3 dq;
    for (int a = 0; a < 3; ++a) dq[a] = glm::dot(toSun, axes[a]) / radii[a];
    for (int y = std::max(lo.y, rowBegin); y <= std::min(hi.y, rowEnd - 1); ++y)
      for (int x = std::max(lo.x, 0); x <= std::min(hi.x, size - 1); ++x) {
        const glm::dvec2 uv = g.origin_m + (glm::dvec2(x, y) + 0.5) * texel_m;
        const glm::dvec3 rel = uv.x * g.axisU + uv.y * g.axisV - c;  // the sun ray's point at coordinate 0, from the centre
        glm::dvec3 q;
        for (int a = 0; a < 3; ++a) q[a] = glm::dot(rel, axes[a]) / radii[a];
        visit(p, x, y, q, dq);
      }
  }
}
}  // namespace

SunShadowMap computeSunShadowMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                 glm::dvec3 cam, int size, double texel_m) {
  SunShadowMap m;
  static_cast<LightSpaceGrid&>(m) = lightGrid(toSun, cam, size, texel_m);
  m.texels.assign(size_t(size) * size_t(size), glm::vec4(1.0f, 1e9f, -1e9f, 0.0f));
  // Two bands of rows, one per core: every texel still takes the particles in their order, so
  // the map is the same bytes as one thread's.
  const int bands = 2;
  parallelFor(bands, [&](int band) {
    forEachFootprintTexel(particles, m, toSun, size * band / bands, size * (band + 1) / bands,
                          [&](const lut::gpu::CloudParticle& p, int x, int y, glm::dvec3 q, glm::dvec3 dq) {
                            const double A = glm::dot(dq, dq);
                            const double B = glm::dot(q, dq);
                            const glm::dvec3 closest = q - dq * (B / A);
                            const double disc = A * (1.0 - glm::dot(closest, closest));
                            if (disc <= 0.0) return;
                            const double half = std::sqrt(disc) / A, mid = -B / A;
                            const double sigma = double(p.centre_m.w) * kMeanChordDensity;
                            glm::vec4& t = m.texels[size_t(y) * size_t(size) + size_t(x)];
                            t.x *= float(std::exp(-sigma * 2.0 * half));
                            t.y = std::min(t.y, float((mid - half) * 1e-3));
                            t.z = std::max(t.z, float((mid + half) * 1e-3));
                          });
  });
  return m;
}

namespace {
struct SunEvent {
  double s, dSigma;
};

// sunDepthKnots over chords [first, first + count), with a scratch vector for the events.
SunDepthTexel knotsOf(const SunChord* first, size_t count, std::vector<SunEvent>& events) {
  using sundepth::SUN_DEPTH_EMPTY;
  using sundepth::SUN_DEPTH_KNOTS;
  using sundepth::sunDepthKnotTau;
  double knots[SUN_DEPTH_KNOTS];
  for (double& k : knots) k = -SUN_DEPTH_EMPTY;
  double tau = 0.0, bottom = -SUN_DEPTH_EMPTY;
  if (count > 0) {
    // Down from the sun: each chord's extinction starts at its high end and stops at its low end.
    events.clear();
    for (size_t i = 0; i < count; ++i) {
      events.push_back({first[i].high, first[i].sigma});
      events.push_back({first[i].low, -first[i].sigma});
    }
    // Ties in s are equal events or cancel out in the sum's value either way; ordering by dSigma
    // as well makes the sums the same bytes whatever order the chords came in.
    std::sort(events.begin(), events.end(),
              [](const SunEvent& a, const SunEvent& b) { return a.s != b.s ? a.s > b.s : a.dSigma > b.dSigma; });
    double sigma = 0.0, s = events[0].s;
    int k = 0;
    for (const SunEvent& e : events) {
      const double next = tau + sigma * (s - e.s);
      for (; k < SUN_DEPTH_KNOTS && next >= sunDepthKnotTau(k); ++k) knots[k] = s - (sunDepthKnotTau(k) - tau) / sigma;
      tau = next;
      sigma = std::max(sigma + e.dSigma, 0.0);
      s = e.s;
    }
    bottom = s;
    // Knots the column does not reach: on the line through the last one reached and the bottom (a
    // column under the top's depth keeps reading 0, at most SUN_DEPTH_TOP_TAU too little).
    if (k > 0 && k < SUN_DEPTH_KNOTS) {
      const double slope = (tau - sunDepthKnotTau(k - 1)) / std::max(knots[k - 1] - s, 1e-9);  // per metre
      for (; k < SUN_DEPTH_KNOTS; ++k)
        knots[k] = slope > 1e-12 ? knots[k - 1] - (sunDepthKnotTau(k) - sunDepthKnotTau(k - 1)) / slope : -SUN_DEPTH_EMPTY;
    }
  }
  SunDepthTexel t;
  t.upper = glm::vec4(float(knots[0]), float(knots[1]), float(knots[2]), float(tau));
  t.lower = glm::vec4(float(knots[3]), float(knots[4]), float(knots[5]), float(bottom));
  return t;
}
}  // namespace

SunDepthTexel sunDepthKnots(const std::vector<SunChord>& chords) {
  std::vector<SunEvent> events;
  return knotsOf(chords.data(), chords.size(), events);
}

std::vector<glm::vec4> sunDepthImageTexels(const SunDepthMap* nearMap, const SunDepthMap* farMap) {
  if (nearMap && farMap && nearMap->size != farMap->size) return {};
  const size_t n = size_t(nearMap ? nearMap->size : farMap ? farMap->size : 1);
  const SunDepthTexel empty = sunDepthKnots({});
  std::vector<glm::vec4> texels;
  texels.reserve(4 * n * n);
  for (const SunDepthMap* map : {nearMap, farMap}) {
    if (map) {
      texels.insert(texels.end(), map->texels.begin(), map->texels.end());
    } else {
      texels.insert(texels.end(), n * n, empty.upper);
      texels.insert(texels.end(), n * n, empty.lower);
    }
  }
  return texels;
}

double farSunDepthTexel_m(const Quality& q) {
  // A map holds a point at full weight 0.1 of its texels in from its edge (sunDepthReadAll's
  // fade), and the camera's texel is snapped (lightGrid): 0.4 n - 1.5 texels around the camera
  // at least, taken as 0.4 n - 2. The particles' centres reach a few per cent past the cut-off
  // (buildParticles keeps a sub-cell whose centre is within it and jitters its particles; in
  // light space the layer's height adds a little more), and their extent beyond that.
  const double reach_m = 1.05 * q.cutoffDistance_m + largestParticleRadius_m(q);
  return kSunDepthTexel_m * std::ceil(reach_m / ((0.4 * kSunDepthTexels - 2.0) * kSunDepthTexel_m));
}

SunDepthMap computeSunDepthMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                               glm::dvec3 cam, int size, double texel_m) {
  SunDepthMap m;
  static_cast<LightSpaceGrid&>(m) = lightGrid(toSun, cam, size, texel_m);
  const size_t half = size_t(size) * size_t(size);
  std::vector<SunEvent> scratch;
  const SunDepthTexel empty = knotsOf(nullptr, 0, scratch);
  m.texels.resize(2 * half);
  std::fill(m.texels.begin(), m.texels.begin() + std::ptrdiff_t(half), empty.upper);
  std::fill(m.texels.begin() + std::ptrdiff_t(half), m.texels.end(), empty.lower);
  // Two bands of rows, one per core, each texel's chords gathered in particle order.
  const int bands = 2;
  parallelFor(bands, [&](int band) {
    const int rowBegin = size * band / bands, rowEnd = size * (band + 1) / bands;
    struct Entry {
      uint32_t texel;
      SunChord chord;
    };
    std::vector<Entry> entries;
    forEachFootprintTexel(particles, m, toSun, rowBegin, rowEnd,
                          [&](const lut::gpu::CloudParticle& p, int x, int y, glm::dvec3 q, glm::dvec3 dq) {
                            const double sigma = double(p.centre_m.w) * kMeanChordDensity;
                            const sundepth::CutSphereChord chord = sundepth::cutSphereChord(q, dq, double(p.extra.y));
                            if (sigma <= 0.0 || chord.rho2 >= 1.0 || chord.levelBelow || chord.t1 <= chord.t0) return;
                            entries.push_back({uint32_t(y * size + x), {chord.t0, chord.t1, sigma}});
                          });
    // Grouped by texel (a counting sort: the particles' order is kept within each).
    const size_t first = size_t(rowBegin) * size_t(size), texels = size_t(rowEnd - rowBegin) * size_t(size);
    std::vector<uint32_t> offsets(texels + 1, 0);
    for (const Entry& e : entries) ++offsets[e.texel - first + 1];
    for (size_t t = 0; t < texels; ++t) offsets[t + 1] += offsets[t];
    std::vector<SunChord> grouped(entries.size());
    std::vector<uint32_t> next(offsets.begin(), offsets.end() - 1);
    for (const Entry& e : entries) grouped[next[e.texel - first]++] = e.chord;
    std::vector<SunEvent> events;
    for (size_t t = 0; t < texels; ++t)
      if (offsets[t] != offsets[t + 1]) {
        const SunDepthTexel k = knotsOf(grouped.data() + offsets[t], offsets[t + 1] - offsets[t], events);
        m.texels[first + t] = k.upper;
        m.texels[half + first + t] = k.lower;
      }
  });
  return m;
}

}  // namespace cumulus::clouds
