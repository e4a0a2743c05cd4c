#include "lut/cloud_luts.hpp"

#include <chrono>
#include <cmath>
#include <cstring>

#include "common/hash.hpp"
#include "common/log.hpp"

namespace cumulus::lut {
namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

template <class T>
void put(std::vector<uint8_t>& out, const T* data, size_t count) {
  const auto* p = reinterpret_cast<const uint8_t*>(data);
  out.insert(out.end(), p, p + count * sizeof(T));
}
}  // namespace

uint64_t cloudLutKey(const CloudLutSettings& s) {
  Hasher h;
  h.str("cumulus-cloud-luts").u64(kCloudLutFormatVersion);
  h.u64(s.particle.seed).str(toString(s.particle.style)).u64(uint64_t(s.particle.noisePeriod));
  h.u64(uint64_t(s.particle.noiseOctaves)).u64(uint64_t(s.particle.volumeSize));
  for (int i = 0; i < 4; ++i) h.u64(uint64_t(s.odSize[i]));
  h.u64(uint64_t(s.odSamples));
  const ScatteringSettings& c = s.scattering;
  for (int i = 0; i < 4; ++i) h.u64(uint64_t(c.lutSize[i]));
  h.f64(c.minOpticalRadius).str(toString(c.phase)).f64(c.gSun).f64(c.gGather).u64(uint64_t(c.maxOrders));
  h.u64(c.extrapolateTail ? 1 : 0).u64(uint64_t(c.fieldRadius)).u64(uint64_t(c.fieldZenith));
  h.u64(uint64_t(c.dirZenith)).u64(uint64_t(c.dirAzimuth)).u64(uint64_t(c.transportSteps));
  h.u64(uint64_t(c.singleScatteringSteps));
  return h.value();
}

std::vector<uint8_t> serialize(const CloudLutTables& t) {
  std::vector<uint8_t> out;
  // Optical depth as UNORM16 (the values are quantised to it when computed), scattering as float.
  std::vector<uint16_t> od(t.opticalDepth.texels.size() * 2);
  for (size_t i = 0; i < t.opticalDepth.texels.size(); ++i) {
    od[2 * i] = uint16_t(std::lround(t.opticalDepth.texels[i].x * 65535.0f));
    od[2 * i + 1] = uint16_t(std::lround(t.opticalDepth.texels[i].y * 65535.0f));
  }
  put(out, od.data(), od.size());
  put(out, t.scattering.single.data(), t.scattering.single.size());
  put(out, t.scattering.multiple.data(), t.scattering.multiple.size());
  return out;
}

Result<CloudLutTables> deserialize(const std::vector<uint8_t>& bytes, const CloudLutSettings& s) {
  const size_t odTexels = size_t(s.odSize.x) * s.odSize.y * s.odSize.z * s.odSize.w;
  const glm::ivec4 n = s.scattering.lutSize;
  const size_t scatTexels = size_t(n.x) * n.y * n.z * n.w;
  const size_t expected = odTexels * 4 + scatTexels * 8;
  if (bytes.size() != expected)
    return makeError(ErrorKind::Corrupt, "cloud LUT payload has " + std::to_string(bytes.size()) + " bytes, expected " +
                                             std::to_string(expected));
  CloudLutTables t;
  t.opticalDepth.size = s.odSize;
  t.opticalDepth.texels.resize(odTexels);
  const uint8_t* p = bytes.data();
  for (size_t i = 0; i < odTexels; ++i) {
    uint16_t v[2];
    std::memcpy(v, p + 4 * i, 4);
    t.opticalDepth.texels[i] = glm::vec2(float(v[0] / 65535.0), float(v[1] / 65535.0));
  }
  p += odTexels * 4;
  t.scattering.size = n;
  t.scattering.minOpticalRadius = s.scattering.minOpticalRadius;
  t.scattering.single.resize(scatTexels);
  t.scattering.multiple.resize(scatTexels);
  std::memcpy(t.scattering.single.data(), p, scatTexels * 4);
  std::memcpy(t.scattering.multiple.data(), p + scatTexels * 4, scatTexels * 4);
  return t;
}

Result<CloudLutTables> loadOrComputeCloudLuts(const CloudLutSettings& s, const BlobCache* cache, CloudLutReport* report) {
  const auto start = Clock::now();
  CloudLutReport local;
  CloudLutReport& rep = report ? *report : local;
  rep = {};
  const uint64_t key = cloudLutKey(s);
  constexpr const char* kName = "cloud-particle";
  if (cache) {
    auto blob = cache->load(kName, key);
    if (blob) {
      auto tables = deserialize(*blob, s);
      if (tables) {
        rep.loadedFromCache = true;
        rep.wall_ms = msSince(start);
        return tables;
      }
      rep.cacheWarning = tables.error().message;
    } else if (blob.error().kind != ErrorKind::NotFound) {
      rep.cacheWarning = blob.error().message;
    }
    if (!rep.cacheWarning.empty()) log::warn(rep.cacheWarning + "; recomputing");
  }
  CloudLutTables t;
  auto t0 = Clock::now();
  const DensityVolume volume = makeDensityVolume(s.particle);
  rep.density_ms = msSince(t0);
  t0 = Clock::now();
  t.opticalDepth = computeOpticalDepth(volume, s.odSize, s.odSamples);
  rep.opticalDepth_ms = msSince(t0);
  t0 = Clock::now();
  t.scattering = computeScattering(s.scattering);
  rep.scattering_ms = msSince(t0);
  rep.scattering = t.scattering.report;
  rep.computed = true;
  if (cache) {
    const auto bytes = serialize(t);
    if (auto st = cache->store(kName, key, bytes.data(), bytes.size()); !st)
      log::warn("cannot store the cloud LUTs in the cache: " + st.error().message);
  }
  rep.wall_ms = msSince(start);
  return t;
}

}  // namespace cumulus::lut
