#pragma once
// The shader library compiled as C++ with Real = double, with table fetches reading the
// tables installed by a TableScope. Only for the CPU reference and tests.
#include "atmosphere/reference.hpp"

namespace cumulus::atmosphere::ref {
CUMULUS_SHADER_TYPES(double)
#include "shared/atmosphere_types.h"

struct BoundTables {
  const Table* transmittance = nullptr;
  const Table* multiscatter = nullptr;
  const Table* irradiance = nullptr;
  const Table* skyView = nullptr;
  const Table* aerialInscatter = nullptr;
  const Table* aerialTransmittance = nullptr;
};
inline thread_local BoundTables gBound;

// Installs tables for the fetch functions below on this thread for its lifetime.
class TableScope {
 public:
  explicit TableScope(const BoundTables& t) : saved_(gBound) { gBound = t; }
  ~TableScope() { gBound = saved_; }
  TableScope(const TableScope&) = delete;
  TableScope& operator=(const TableScope&) = delete;

 private:
  BoundTables saved_;
};

inline IVec2 size2(const Table* t) { return IVec2(t->width, t->height); }
inline IVec2 transmittanceSize() { return size2(gBound.transmittance); }
inline Vec3 fetchTransmittance(IVec2 p) { return gBound.transmittance->at(p.x, p.y); }
inline IVec2 multiscatterSize() { return size2(gBound.multiscatter); }
inline Vec3 fetchMultiscatter(IVec2 p) { return gBound.multiscatter->at(p.x, p.y); }
inline IVec2 irradianceSize() { return size2(gBound.irradiance); }
inline Vec3 fetchIrradiance(IVec2 p) { return gBound.irradiance->at(p.x, p.y); }
inline IVec2 skyViewSize() { return size2(gBound.skyView); }
inline Vec3 fetchSkyView(IVec2 p) { return gBound.skyView->at(p.x, p.y); }
inline IVec3 aerialSize() {
  const Table* t = gBound.aerialInscatter;
  return IVec3(t->width, t->height, t->depth);
}
inline Vec3 fetchAerialInscatter(IVec3 p) { return gBound.aerialInscatter->at(p.x, p.y, p.z); }
inline Vec3 fetchAerialTransmittance(IVec3 p) { return gBound.aerialTransmittance->at(p.x, p.y, p.z); }

#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_MULTISCATTER
#define ATMO_HAS_IRRADIANCE
#define ATMO_HAS_SKYVIEW
#define ATMO_HAS_AERIAL
#include "lib/atmosphere.glsl"

AtmosphereParams widen(const gpu::AtmosphereParams& p);
SkyFrameParams widen(const gpu::SkyFrameParams& f);

}  // namespace cumulus::atmosphere::ref
