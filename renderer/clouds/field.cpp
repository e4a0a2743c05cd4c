#include "clouds/field.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include "clouds/diffusion_lib.hpp"
#include "common/base64.hpp"
#include "common/parallel.hpp"
#include "image/png.hpp"
#include "lut/noise.hpp"

namespace cumulus::clouds {
namespace {
// Cloud shape from the coverage field's interior (0 at a cloud's edge, 1 inside it): particles
// grow from kEdgeSize of their full size at the edge, and so does their extinction from
// kEdgeDensity of it (thinner, smaller puffs fringe a cloud; larger, denser ones make its body, so
// a cloud reads as a heap and not as a field of equal puffs); an upper layer k needs an interior
// of at least kUpperLayerInterior x k (towers rise from the middle). Jitter moves a particle up to
// kJitter / 2 cells from its cell's centre, which breaks up the grid.
constexpr double kEdgeSize = 0.45;
constexpr double kEdgeDensity = 0.4;
constexpr double kUpperLayerInterior = 0.3;
constexpr double kJitter = 0.8;
// A particle's extinction rises from 0 over this much coverage (or interior) above the
// threshold where it appears.
constexpr double kFadeIn = 0.12;
// A cell is split into at most kMaxSplit x kMaxSplit sub-cells (Quality::largestCell_m).
constexpr int kMaxSplit = 4;
// Horizontal radius in cells of a full-size particle: 0.63-1.04 (x 1.15 of the 0.55-0.9 range),
// so that neighbours overlap into one body.
constexpr double kRadiusScale = 1.15;
constexpr double kPi = 3.14159265358979323846;
double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}
// A stable hash of integers (splitmix64 finaliser): per-cell randomness that does not depend
// on iteration order, threads or the camera.
uint64_t mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
double unit(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }
// A world vector in a particle's unit-sphere frame (per axis, its component over that radius), as
// toParticleUnits in shaders/clouds/common.glsl.
glm::dvec3 toParticleUnits(const lut::gpu::CloudParticle& p, glm::dvec3 v) {
  return {glm::dot(v, glm::dvec3(glm::vec3(p.axisX))) / p.axisX.w, glm::dot(v, glm::dvec3(glm::vec3(p.axisY))) / p.axisY.w,
          glm::dot(v, glm::dvec3(glm::vec3(p.axisZ))) / p.axisZ.w};
}
}  // namespace

Result<Quality> qualityPreset(const std::string& name) {
  Quality q;
  if (name == "draft") {
    q.rings = 4;
    q.innerCellSize_m = 400.0;
    q.cellsPerSide = 12;
    q.layersPerCell = 1;
    q.cutoffDistance_m = 30000.0;
    q.largestCell_m = 3200.0;  // its largest cells: no split (draft is for speed)
    q.downscale = 4;
  } else if (name == "normal") {
    // the defaults
  } else if (name == "high") {
    q.rings = 6;
    q.innerCellSize_m = 200.0;
    q.cellsPerSide = 20;
    q.layersPerCell = 3;
    q.cutoffDistance_m = 60000.0;
    q.largestCell_m = 800.0;
    q.downscale = 1;
  } else {
    return makeError(ErrorKind::InvalidArgument, "unknown quality preset '" + name + "' (draft, normal, high)");
  }
  return q;
}

double largestParticleRadius_m(const Quality& q) {
  double largest = 0.0;
  for (int ring = 0; ring < q.rings; ++ring) {
    const double c = q.innerCellSize_m * std::pow(2.0, ring);
    const int sub = c > q.largestCell_m ? std::min(kMaxSplit, int(std::ceil(c / q.largestCell_m - 1e-9))) : 1;
    largest = std::max(largest, c / sub);
  }
  return kRadiusScale * 0.9 * largest;  // the horizontal radius, the larger of a particle's
}

double coverageAt(const CloudSettings& s, glm::dvec2 xz) { return CoverageField(s).at(xz); }

double CoverageField::at(glm::dvec2 xz) const { return sample(xz).coverage; }

CoverageSample CoverageField::sample(glm::dvec2 xz) const {
  const CloudSettings& s = s_;
  const lut::TileableNoise& noise = noise_;
  // Advected: the field moves with the wind (x east = +X, north = -Z).
  const glm::dvec2 p = xz - glm::dvec2(s.wind_mps.x, -s.wind_mps.y) * s.time_s;
  // Two scales: cloud groups (12 km) and single clouds (3 km). The noise tiles every 256
  // lattice cells, i.e. every 768 km: far beyond the cut-off.
  const double groups = s.weatherMap ? s.weatherMap->sample(p) : noise.fbm01(glm::dvec3(p / 12000.0, 0.5), 256, 3);
  const double singles = noise.fbm01(glm::dvec3(p / 3000.0, 7.5), 256, 3);
  const double v = 0.45 * groups + 0.55 * singles;
  // Threshold so that coverage 0 clears the sky and 1 fills it; the fBm is ~N(0.5, 0.1).
  const double threshold = 0.5 + 0.25 * (0.5 - s.coverage) * 2.0;
  // The interior rises over 0.12 of the fBm above the threshold: about one standard deviation.
  return {smoothstep(threshold - 0.04, threshold + 0.06, v), smoothstep(threshold, threshold + 0.12, v)};
}

Result<WeatherMap> decodeWeatherMap(const std::string& pngBase64, glm::dvec2 extent_m) {
  const auto bytes = base64Decode(pngBase64);
  if (!bytes) return makeError(ErrorKind::InvalidArgument, "is not valid base64");
  auto png = image::decodePng(*bytes);
  if (!png) return makeError(ErrorKind::InvalidArgument, "is not a PNG image: " + png.error().message);
  if (png->width > 4096 || png->height > 4096)
    return makeError(ErrorKind::InvalidArgument, "is larger than 4096 x 4096 pixels");
  WeatherMap m;
  m.width = png->width;
  m.height = png->height;
  m.extent_m = extent_m;
  m.values.resize(size_t(m.width) * m.height);
  const double maxCode = png->bits == 16 ? 65535.0 : 255.0;
  for (size_t i = 0; i < m.values.size(); ++i) m.values[i] = float(png->samples[i * size_t(png->channels)] / maxCode);
  return m;
}

double WeatherMap::sample(glm::dvec2 xz) const {
  if (width <= 0 || height <= 0) return 0.0;
  const double u = (xz.x / extent_m.x + 0.5) * width - 0.5, v = (xz.y / extent_m.y + 0.5) * height - 0.5;
  const double fu = std::floor(u), fv = std::floor(v);
  auto at = [&](long x, long y) {
    x = ((x % width) + width) % width;
    y = ((y % height) + height) % height;
    return double(values[size_t(y) * width + size_t(x)]);
  };
  const long x0 = long(fu), y0 = long(fv);
  const double a = u - fu, b = v - fv;
  return (at(x0, y0) * (1 - a) + at(x0 + 1, y0) * a) * (1 - b) + (at(x0, y0 + 1) * (1 - a) + at(x0 + 1, y0 + 1) * a) * b;
}

CoverageGrid coverageGrid(const CloudSettings& s, glm::dvec3 cam, int size, double texel_m) {
  CoverageGrid g;
  g.size = size;
  g.texel_m = texel_m;
  g.origin_m = (glm::floor(glm::dvec2(cam.x, cam.z) / texel_m) - double(size / 2)) * texel_m;
  g.values.assign(size_t(size) * size_t(size), 0.0f);
  const CoverageField field(s);
  parallelFor(size, [&](int row) {
    for (int col = 0; col < size; ++col)
      g.values[size_t(row) * size_t(size) + size_t(col)] =
          float(field.at(g.origin_m + (glm::dvec2(col, row) + 0.5) * texel_m));
  });
  // Prefiltered (two 3x3 binomial passes): far away a pixel's footprint on the layer spans
  // several texels along the view, and point samples of the thresholded field alias into
  // streaks at grazing angles.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<float> blurred(g.values.size());
    auto at = [&](int x, int y) {
      return g.values[size_t(std::clamp(y, 0, size - 1)) * size_t(size) + size_t(std::clamp(x, 0, size - 1))];
    };
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        float sum = 0.0f;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) sum += at(x + dx, y + dy) * float((2 - std::abs(dx)) * (2 - std::abs(dy)));
        blurred[size_t(y) * size_t(size) + size_t(x)] = sum / 16.0f;
      }
    g.values.swap(blurred);
  }
  double sum = 0.0;
  for (float v : g.values) sum += double(v);
  g.mean = g.values.empty() ? 0.0 : sum / double(g.values.size());
  return g;
}

double flatLayerOpticalThickness(const CloudSettings& s) {
  return kSigmaBase_per_m * s.density * kMeanChordDensity * s.thickness_m;
}

double cutoffFade(const Quality& q, double distance) {
  return 1.0 - smoothstep(0.8 * q.cutoffDistance_m, q.cutoffDistance_m, distance);
}

namespace {
// ringWeight without the cut-off fade.
double ringHandOver(const Quality& q, int ring, double d) {
  auto half = [&](int k) { return 0.5 * q.cellsPerSide * q.innerCellSize_m * std::pow(2.0, k); };
  auto cell = [&](int k) { return q.innerCellSize_m * std::pow(2.0, k); };
  double w = 1.0;
  // The band where ring k-1 hands over to ring k: one ring-k cell wide, inside what ring k-1
  // covers wherever its snapped centre is (at most half a ring-k cell from the camera).
  if (ring > 0) {
    const double outer = half(ring - 1) - 0.5 * cell(ring);
    w *= smoothstep(outer - cell(ring), outer, d);
  }
  if (ring < q.rings - 1) {
    const double outer = half(ring) - 0.5 * cell(ring + 1);
    w *= 1.0 - smoothstep(outer - cell(ring + 1), outer, d);
  }
  return w;
}
}  // namespace

double ringWeight(const Quality& q, int ring, double d, double distance) {
  return ringHandOver(q, ring, d) * cutoffFade(q, distance);
}

std::vector<lut::gpu::CloudParticle> buildParticles(const CloudSettings& s, glm::dvec3 cam) {
  struct Item {
    lut::gpu::CloudParticle p;
    double distance;
    uint64_t key;
  };
  std::vector<Item> items;
  const Quality& q = s.quality;
  const double R = s.planetRadius_m;
  const glm::dvec3 planetCentre(0.0, -R, 0.0);
  const int n = q.cellsPerSide;
  const int L = std::max(1, q.layersPerCell);
  const CoverageField field(s);
  // The particles of one (sub-)cell of size sc centred at subCentre, with ring weight w: one per
  // layer, deterministic per world cell.
  auto addCell = [&](int ring, glm::dvec2 subCentre, double sc, double w) {
    const CoverageSample cs = field.sample(subCentre);
    const double cov = cs.coverage;
    if (cov < 0.02) return;
    // World cell index: the same world cell gets the same particles from any camera.
    const int64_t ix = int64_t(std::llround(subCentre.x / sc - 0.5)), iz = int64_t(std::llround(subCentre.y / sc - 0.5));
    for (int layer = 0; layer < L; ++layer) {
      const uint64_t key = mix(mix(mix(mix(s.seed) ^ uint64_t(ring)) ^ uint64_t(ix)) ^ uint64_t(iz)) ^ uint64_t(layer);
      const double h1 = unit(mix(key + 1)), h2 = unit(mix(key + 2)), h3 = unit(mix(key + 3)), h4 = unit(mix(key + 4));
      const double h5 = unit(mix(key + 5));
      // Upper layers are smaller and present only inside a cloud (towers).
      const double layerCov = cov - 0.35 * layer;
      if (layerCov <= 0.02) continue;
      if (layer > 0 && cs.interior < kUpperLayerInterior * layer) continue;
      const double size = (kEdgeSize + (1.0 - kEdgeSize) * cs.interior) * (0.5 + 0.5 * std::sqrt(std::min(layerCov, 1.0)));
      const double rh = sc * (0.55 + 0.35 * h1) * size * (1.0 - 0.2 * layer) * kRadiusScale;
      const double rv = std::min(0.5 * s.thickness_m * (0.6 + 0.4 * h2) * size, 0.9 * rh);
      const glm::dvec2 jitter = (glm::dvec2(h3, h4) - 0.5) * (kJitter * sc);
      const glm::dvec2 xz = subCentre + jitter;
      // Flat bases: the lowest layer's ellipsoid is cut 0.4 of its height below the centre,
      // at the base altitude; upper layers sit on it.
      const double cutLocal = -0.4;
      const double altitude = s.baseAltitude_m + rv * 0.4 + layer * 0.7 * rv;
      const double horiz2 = xz.x * xz.x + xz.y * xz.y;
      const double y = std::sqrt(std::max((R + altitude) * (R + altitude) - horiz2, 0.0)) - R;
      const glm::dvec3 worldCentre(xz.x, y, xz.y);
      const glm::dvec3 up = glm::normalize(worldCentre - planetCentre);
      const double rot = 2.0 * kPi * h5;
      // A horizontal frame rotated by rot about the local vertical.
      glm::dvec3 east = glm::normalize(glm::cross(up, glm::dvec3(0.0, 0.0, 1.0)));
      glm::dvec3 south = glm::cross(east, up);
      const glm::dvec3 ax = east * std::cos(rot) + south * std::sin(rot);
      const glm::dvec3 az = glm::cross(ax, up);
      lut::gpu::CloudParticle p{};
      const glm::dvec3 relCentre = worldCentre - cam;
      // A particle fades in with its layer's coverage (and an upper one with the interior)
      // instead of appearing at full extinction where they cross their thresholds: the
      // advected field moves those crossings over the fixed cells as time goes on.
      const double presence = smoothstep(0.02, 0.02 + kFadeIn, layerCov) *
                              (layer > 0 ? smoothstep(kUpperLayerInterior * layer, kUpperLayerInterior * layer + kFadeIn, cs.interior) : 1.0);
      const double sigma_per_m =
          kSigmaBase_per_m * s.density * w * presence * (kEdgeDensity + (1.0 - kEdgeDensity) * cs.interior);
      p.centre_m = glm::vec4(glm::vec3(relCentre), float(sigma_per_m));
      p.axisX = glm::vec4(glm::vec3(ax), float(rh));
      p.axisY = glm::vec4(glm::vec3(up), float(rv));
      p.axisZ = glm::vec4(glm::vec3(az), float(rh * (0.8 + 0.2 * h2)));
      p.extra = glm::vec4(float(rot), layer == 0 ? float(cutLocal) : -1.0f, 0.0f, 0.0f);  // unoccluded until computeLightOcclusion
      // z: the outline's noise seed (24 bits, exact); w: the exit factor, 1 until computeLightOcclusion
      p.column = glm::vec4(0.0f, 0.0f, float(mix(key + 6) & 0xffffffu), 1.0f);
      items.push_back({p, glm::length(relCentre), key});
    }
  };
  for (int ring = 0; ring < q.rings; ++ring) {
    const double c = q.innerCellSize_m * std::pow(2.0, ring);
    // Snapped to twice the cell size, so the next ring's cells align with this ring's square.
    const glm::dvec2 centre = glm::round(glm::dvec2(cam.x, cam.z) / (2.0 * c)) * (2.0 * c);
    const int sub = c > q.largestCell_m ? std::min(kMaxSplit, int(std::ceil(c / q.largestCell_m - 1e-9))) : 1;
    const double sc = c / sub;
    for (int j = -n / 2; j < n / 2; ++j)
      for (int i = -n / 2; i < n / 2; ++i) {
        const glm::dvec2 cellCentre = centre + (glm::dvec2(i, j) + 0.5) * c;
        const glm::dvec2 rel = cellCentre - glm::dvec2(cam.x, cam.z);
        const double cheb = std::max(std::abs(rel.x), std::abs(rel.y));
        const double handOver = ringHandOver(q, ring, cheb);
        if (handOver <= 0.0) continue;
        // A cell larger than largestCell_m is split: each sub-cell samples the field and gets its
        // own particles (cloud-sized far away too), with the cell's ring weight.
        for (int sj = 0; sj < sub; ++sj)
          for (int si = 0; si < sub; ++si) {
            const glm::dvec2 subCentre = cellCentre + (glm::dvec2(si, sj) + 0.5 - 0.5 * sub) * sc;
            // The cut-off fade at the sub-cell's own distance (a 4.8 km cell's sub-cells lie up to
            // 1.7 km from its centre); the ring hand-over stays the cell's.
            const double w = handOver * cutoffFade(q, glm::length(subCentre - glm::dvec2(cam.x, cam.z)));
            if (w <= 0.0) continue;
            addCell(ring, subCentre, sc, w);
          }
      }
  }
  // Back to front; equal distances (rare) ordered by the per-particle key: deterministic.
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    if (a.distance != b.distance) return a.distance > b.distance;
    return a.key < b.key;
  });
  std::vector<lut::gpu::CloudParticle> out;
  out.reserve(items.size());
  for (const auto& it : items) out.push_back(it.p);
  return out;
}

ColumnDepths columnDepths(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 direction, double tileSize_m) {
  const size_t n = particles.size();
  ColumnDepths out;
  out.toward.assign(n, 0.0);
  out.away.assign(n, 0.0);
  if (n == 0) return out;
  // Light-space frame: u, v span the plane perpendicular to the direction (the sun's, say).
  const glm::dvec3 l = glm::normalize(direction);
  const glm::dvec3 u = glm::normalize(glm::cross(l, std::abs(l.y) < 0.99 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0)));
  const glm::dvec3 v = glm::cross(l, u);
  struct Info {
    glm::dvec3 c;
    double depth;   // along the sun direction
    double radius;  // bounding
  };
  std::vector<Info> info(n);
  double minU = 1e300, minV = 1e300, maxU = -1e300, maxV = -1e300;
  for (size_t i = 0; i < n; ++i) {
    const auto& p = particles[i];
    info[i].c = glm::dvec3(glm::vec3(p.centre_m));
    info[i].depth = glm::dot(info[i].c, l);
    info[i].radius = std::max({p.axisX.w, p.axisY.w, p.axisZ.w});
    minU = std::min(minU, glm::dot(info[i].c, u) - info[i].radius);
    maxU = std::max(maxU, glm::dot(info[i].c, u) + info[i].radius);
    minV = std::min(minV, glm::dot(info[i].c, v) - info[i].radius);
    maxV = std::max(maxV, glm::dot(info[i].c, v) + info[i].radius);
  }
  const int nu = std::clamp(int((maxU - minU) / tileSize_m) + 1, 1, 1024);
  const int nv = std::clamp(int((maxV - minV) / tileSize_m) + 1, 1, 1024);
  const double su = (maxU - minU) / nu + 1e-9, sv = (maxV - minV) / nv + 1e-9;
  // Per-tile lists in order of distance towards the sun (nearest the sun last): ordered by a
  // stable key, so the result never depends on insertion order.
  // One flat array of lists (offsets, then entries): tens of thousands of tiles, most of them
  // empty, cost more as separate vectors than the walks themselves.
  struct TileList {
    const uint32_t *first, *last;
    const uint32_t* begin() const { return first; }
    const uint32_t* end() const { return last; }
  };
  struct Lists {
    std::vector<uint32_t> offsets, entries;
    TileList at(size_t t) const { return {entries.data() + offsets[t], entries.data() + offsets[t + 1]}; }
  };
  // Every particle is listed in the tiles its bounding square, widened by marginRadii of its
  // radius, overlaps.
  auto buildLists = [&](double marginRadii) {
    auto tileRange = [&](size_t i, int& u0, int& u1, int& v0, int& v1) {
      const double pu = glm::dot(info[i].c, u), pv = glm::dot(info[i].c, v), r = info[i].radius * (1.0 + marginRadii);
      u0 = std::clamp(int((pu - r - minU) / su), 0, nu - 1), u1 = std::clamp(int((pu + r - minU) / su), 0, nu - 1);
      v0 = std::clamp(int((pv - r - minV) / sv), 0, nv - 1), v1 = std::clamp(int((pv + r - minV) / sv), 0, nv - 1);
    };
    Lists lists;
    lists.offsets.assign(size_t(nu) * nv + 1, 0);
    for (size_t i = 0; i < n; ++i) {
      int u0, u1, v0, v1;
      tileRange(i, u0, u1, v0, v1);
      for (int b = v0; b <= v1; ++b)
        for (int a = u0; a <= u1; ++a) ++lists.offsets[size_t(b) * nu + a + 1];
    }
    for (size_t t = 1; t < lists.offsets.size(); ++t) lists.offsets[t] += lists.offsets[t - 1];
    lists.entries.resize(lists.offsets.back());
    std::vector<uint32_t> filled(lists.offsets.begin(), lists.offsets.end() - 1);
    for (size_t i = 0; i < n; ++i) {
      int u0, u1, v0, v1;
      tileRange(i, u0, u1, v0, v1);
      for (int b = v0; b <= v1; ++b)
        for (int a = u0; a <= u1; ++a) lists.entries[filled[size_t(b) * nu + a]++] = uint32_t(i);
    }
    return lists;
  };
  Lists walkLists = buildLists(0.0);
  for (size_t t = 0; t + 1 < walkLists.offsets.size(); ++t)
    std::sort(walkLists.entries.begin() + walkLists.offsets[t], walkLists.entries.begin() + walkLists.offsets[t + 1],
              [&](uint32_t a, uint32_t b) { return info[a].depth != info[b].depth ? info[a].depth < info[b].depth : a < b; });
  // The optical depth that the ray from particle i's centre along +l (towards the sun) or -l
  // (away from it) cuts through the other particles of its tile: the chords of their ellipsoids
  // beyond the centre, times their extinction and mean chord density. Every particle of the list
  // is tried in both directions (one whose centre lies just behind i may still reach ahead of it),
  // and the whole list is walked: the diffuse light (lib/diffusion.glsl) still changes where the
  // direct light is long gone.
  auto columnDepth = [&](size_t i, bool towardsSun) {
    const double pu = glm::dot(info[i].c, u), pv = glm::dot(info[i].c, v);
    const int a = std::clamp(int((pu - minU) / su), 0, nu - 1), b = std::clamp(int((pv - minV) / sv), 0, nv - 1);
    const glm::dvec3 d = towardsSun ? l : -l;
    double tau = 0.0;
    for (uint32_t j : walkLists.at(size_t(b) * nu + a)) {
      if (j == i) continue;
      const auto& o = particles[j];
      // The ray centre_i + s d (s >= 0) through ellipsoid o, in o's unit-sphere frame.
      const glm::dvec3 rel = info[i].c - info[j].c;
      const glm::dvec3 q = toParticleUnits(o, rel), dq = toParticleUnits(o, d);
      const double qa = glm::dot(dq, dq), qb = glm::dot(q, dq), qc = glm::dot(q, q) - 1.0;
      const double disc = qb * qb - qa * qc;
      if (disc <= 0.0) continue;
      const double s0 = std::max((-qb - std::sqrt(disc)) / qa, 0.0), s1 = (-qb + std::sqrt(disc)) / qa;
      if (s1 <= s0) continue;
      tau += double(o.centre_m.w) * kMeanChordDensity * (s1 - s0);
    }
    return tau;
  };
  // Each particle writes only its own entries: the same result on any number of cores.
  std::vector<double> toward(n, 0.0), away(n, 0.0);
  parallelFor(int(n), [&](int k) {
    const size_t i = size_t(k);
    toward[i] = columnDepth(i, true);
    away[i] = columnDepth(i, false);
  });
  // Smoothing over the neighbours beside each particle (within 1.5 x their summed radii and
  // twice the neighbour's radius across the light, and less than half of the summed radii apart
  // along the sun), weighted by extinction and closeness: soft shadow edges instead of
  // per-particle steps. In optical depth, so that a deep column stays
  // deep; a neighbour above or below along the sun is left out, as its depth includes this
  // particle's own chord (averaging it in would make the particle shadow itself). Every limit
  // tapers to 0 rather than cutting: radii and extinctions change smoothly with the wind and
  // time, and so must the light. The neighbours come from lists in which each particle is
  // widened to twice its radius: one whose centre lies within twice its own radius of i's across
  // the light (in u and v) is in i's list wherever the tile grid falls, so the taper there keeps
  // the grid (which follows the particles' extent) and the tile size out of the result. Beside
  // a neighbour of the same size that reach (2 r) lies inside the distance taper's (3 r).
  const Lists near = buildLists(1.0);
  parallelFor(int(n), [&](int k) {
    const size_t i = size_t(k);
    const double pu = glm::dot(info[i].c, u), pv = glm::dot(info[i].c, v);
    const int a = std::clamp(int((pu - minU) / su), 0, nu - 1), b = std::clamp(int((pv - minV) / sv), 0, nv - 1);
    double sum = toward[i] * 2.0, sumAway = away[i] * 2.0, weight = 2.0;
    for (uint32_t j : near.at(size_t(b) * nu + a)) {
      if (j == i) continue;
      const glm::dvec3 rel = info[j].c - info[i].c;
      const double reach = info[i].radius + info[j].radius;
      // Beyond a taper's end the weight is 0: rejected before the square root and the exponential.
      if (std::abs(info[j].depth - info[i].depth) >= 0.5 * reach || glm::dot(rel, rel) >= 2.25 * reach * reach) continue;
      const double d = glm::length(rel);
      const double across = std::max(std::abs(glm::dot(rel, u)), std::abs(glm::dot(rel, v))) / (2.0 * info[j].radius);
      const double taper = (1.0 - smoothstep(1.0 * reach, 1.5 * reach, d)) *
                           (1.0 - smoothstep(0.3 * reach, 0.5 * reach, std::abs(info[j].depth - info[i].depth))) *
                           (1.0 - smoothstep(0.7, 1.0, across));
      if (taper <= 0.0) continue;
      const double w = taper * particles[j].centre_m.w / (particles[i].centre_m.w + 1e-9) * std::exp(-d / (info[i].radius + 1e-9));
      sum += toward[j] * w;
      sumAway += away[j] * w;
      weight += w;
    }
    out.toward[i] = sum / weight;
    out.away[i] = sumAway / weight;
  });
  return out;
}

namespace {
// The distance from a particle's centre to its surface (or its flat base) along unit world
// direction d, in metres.
double centreToSurface_m(const lut::gpu::CloudParticle& p, glm::dvec3 d) {
  const glm::dvec3 dq = toParticleUnits(p, d);
  double t = 1.0 / std::max(glm::length(dq), 1e-12);
  if (dq.y < -1e-12) t = std::min(t, double(p.extra.y) / dq.y);  // the base at unit y = extra.y (< 0)
  return t;
}
}  // namespace

double exitFactor(const lut::gpu::CloudParticle& p, glm::dvec3 toSun, double othersAlongSun, double othersVertical) {
  const glm::dvec3 l = glm::normalize(toSun), up(glm::vec3(p.axisY));
  const double selfSigma = double(p.centre_m.w) * kMeanChordDensity;
  const double tauSun = othersAlongSun + selfSigma * (centreToSurface_m(p, l) + centreToSurface_m(p, -l));
  const double tauVertical = othersVertical + ref::particleVerticalDepth(selfSigma, p.axisY.w, p.extra.y);
  return ref::slabExitFactor(glm::dot(l, up), tauSun, tauVertical);
}

void computeLightOcclusion(std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun, double tileSize_m) {
  // Skylight comes from above and the lit ground from below: the columns along the vertical at
  // the camera (within the cut-off the layer's curvature turns it by under half a degree).
  // Computed beside the sun's, on a thread of its own: each walk spreads over the cores, but
  // its lists are built and sorted on one, and two side by side fill those gaps (cpu.occlusion
  // 13.7-14.6 -> 10.3-11.4 ms, same bytes; on one core the phase took 18.8 ms, on two 15.1). The
  // sun depth maps, tried the same way, got slower (14.1 -> 15.3 ms).
  ColumnDepths vertical;
  std::thread verticalThread([&] { vertical = columnDepths(particles, glm::dvec3(0.0, 1.0, 0.0), tileSize_m); });
  const ColumnDepths sun = columnDepths(particles, toSun, tileSize_m);
  verticalThread.join();
  for (size_t i = 0; i < particles.size(); ++i) {
    particles[i].extra.z = float(sun.toward[i]);
    particles[i].extra.w = float(sun.away[i]);
    particles[i].column.x = float(vertical.toward[i]);
    particles[i].column.y = float(vertical.away[i]);
    particles[i].column.w = float(exitFactor(particles[i], toSun, sun.toward[i] + sun.away[i], vertical.toward[i] + vertical.away[i]));
  }
}

}  // namespace cumulus::clouds
