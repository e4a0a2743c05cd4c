#include "atmosphere/reference.hpp"

#include <cstring>

#include "atmosphere/reference_lib.hpp"
#include "common/parallel.hpp"

namespace cumulus::atmosphere::ref {

AtmosphereParams widen(const gpu::AtmosphereParams& p) {
  AtmosphereParams d;
  d.rayleighScattering_per_m = Vec3(p.rayleighScattering_per_m);
  d.bottomRadius_m = p.bottomRadius_m;
  d.mieScattering_per_m = Vec3(p.mieScattering_per_m);
  d.topRadius_m = p.topRadius_m;
  d.mieExtinction_per_m = Vec3(p.mieExtinction_per_m);
  d.rayleighScaleHeight_m = p.rayleighScaleHeight_m;
  d.ozoneAbsorption_per_m = Vec3(p.ozoneAbsorption_per_m);
  d.mieScaleHeight_m = p.mieScaleHeight_m;
  d.groundAlbedo = Vec3(p.groundAlbedo);
  d.miePhaseG = p.miePhaseG;
  d.solarIrradiance = Vec3(p.solarIrradiance);
  d.ozoneCenterAltitude_m = p.ozoneCenterAltitude_m;
  d.unused0 = Vec3(0.0);
  d.ozoneHalfWidth_m = p.ozoneHalfWidth_m;
  d.unused1 = Vec3(0.0);
  d.sunAngularRadius_rad = p.sunAngularRadius_rad;
  return d;
}

SkyFrameParams widen(const gpu::SkyFrameParams& f) {
  SkyFrameParams d;
  d.cameraPosition_m = Vec4(f.cameraPosition_m);
  d.cameraForward = Vec4(f.cameraForward);
  d.cameraRight = Vec4(f.cameraRight);
  d.cameraUp = Vec4(f.cameraUp);
  d.sunDirection = Vec4(f.sunDirection);
  d.projection = Vec4(f.projection);
  d.aerial = Vec4(f.aerial);
  return d;
}

Table Table::fromRgba32f(const std::vector<uint8_t>& bytes, vk::Extent3 e) {
  Table t(int(e.width), int(e.height), int(e.depth));
  std::vector<float> f(bytes.size() / sizeof(float));
  std::memcpy(f.data(), bytes.data(), f.size() * sizeof(float));
  for (size_t i = 0; i < t.texels.size() && 4 * i + 2 < f.size(); ++i) t.texels[i] = {f[4 * i], f[4 * i + 1], f[4 * i + 2]};
  return t;
}

namespace {
// Runs fn(y) for every row on all cores; each worker installs the same tables.
template <class Fn>
void forRows(int rows, const BoundTables& bound, Fn fn) {
  parallelFor(rows, [&](int y) {
    TableScope scope(bound);
    fn(y);
  });
}
}  // namespace

PrecomputedTables computePrecomputed(const gpu::AtmosphereParams& params, const LutSizes& sizes) {
  const AtmosphereParams atm = widen(params);
  PrecomputedTables t;
  t.transmittance = Table(int(sizes.transmittance.width), int(sizes.transmittance.height));
  forRows(t.transmittance.height, {}, [&](int y) {
    for (int x = 0; x < t.transmittance.width; ++x)
      t.transmittance.at(x, y) = transmittanceTexel(atm, IVec2(x, y), size2(&t.transmittance));
  });
  t.multiscatter = Table(int(sizes.multiscatter.width), int(sizes.multiscatter.height));
  BoundTables b;
  b.transmittance = &t.transmittance;
  forRows(t.multiscatter.height, b, [&](int y) {
    for (int x = 0; x < t.multiscatter.width; ++x)
      t.multiscatter.at(x, y) = multiscatterTexel(atm, IVec2(x, y), size2(&t.multiscatter));
  });
  t.irradiance = Table(int(sizes.irradiance.width), int(sizes.irradiance.height));
  b.multiscatter = &t.multiscatter;
  forRows(t.irradiance.height, b, [&](int y) {
    for (int x = 0; x < t.irradiance.width; ++x)
      t.irradiance.at(x, y) = irradianceTexel(atm, IVec2(x, y), size2(&t.irradiance));
  });
  return t;
}

Table computeSkyView(const gpu::AtmosphereParams& params, const PrecomputedTables& t, const gpu::SkyFrameParams& frameF,
                     vk::Extent3 size) {
  const AtmosphereParams atm = widen(params);
  const SkyFrameParams frame = widen(frameF);
  Table out(int(size.width), int(size.height));
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  b.irradiance = &t.irradiance;
  const Vec3 cam = planetPosition(atm, Vec3(frame.cameraPosition_m));
  const double r = length(cam);
  const double muSun = dot(cam / r, Vec3(frame.sunDirection));
  forRows(out.height, b, [&](int y) {
    for (int x = 0; x < out.width; ++x) out.at(x, y) = skyViewTexel(atm, r, muSun, IVec2(x, y), size2(&out));
  });
  return out;
}

AerialTables computeAerial(const gpu::AtmosphereParams& params, const PrecomputedTables& t,
                           const gpu::SkyFrameParams& frameF, vk::Extent3 size) {
  const AtmosphereParams atm = widen(params);
  const SkyFrameParams frame = widen(frameF);
  AerialTables out{Table(int(size.width), int(size.height), int(size.depth)),
                   Table(int(size.width), int(size.height), int(size.depth))};
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  forRows(int(size.height), b, [&](int y) {
    for (int x = 0; x < int(size.width); ++x) {
      const Vec3 dir = aerialViewDirection(frame, IVec2(x, y), IVec2(int(size.width), int(size.height)));
      Vec3 inscatter(0.0), transmittance(1.0);
      double t0 = 0.0;
      for (int k = 0; k < int(size.depth); ++k) {
        const double t1 = aerialSliceDistance(frame, k, int(size.depth));
        const ScatteringResult seg = aerialSegment(atm, frame, dir, t0, t1);
        inscatter += transmittance * seg.radiance;
        transmittance *= seg.transmittance;
        t0 = t1;
        out.inscatter.at(x, y, k) = inscatter;
        out.transmittance.at(x, y, k) = transmittance;
      }
    }
  });
  return out;
}

glm::dvec3 skyPixel(const gpu::AtmosphereParams& params, const PrecomputedTables& t, const Table& skyView,
                    const gpu::SkyFrameParams& frameF, double px, double py) {
  const AtmosphereParams atm = widen(params);
  const SkyFrameParams frame = widen(frameF);
  BoundTables b;
  b.transmittance = &t.transmittance;
  b.multiscatter = &t.multiscatter;
  b.irradiance = &t.irradiance;
  b.skyView = &skyView;
  TableScope scope(b);
  return skyRadiance(atm, frame, Vec2(px, py));
}

glm::dvec3 transmittanceToTopDirect(const gpu::AtmosphereParams& params, double r, double mu, int steps) {
  return computeTransmittanceToTop(widen(params), r, mu, steps);
}

}  // namespace cumulus::atmosphere::ref
