#include "atmosphere/settings.hpp"

#include <cmath>
#include <cstring>

#include "common/hash.hpp"
#include "embedded_shaders.h"

namespace cumulus::atmosphere {

gpu::AtmosphereParams toGpu(const AtmosphereSettings& s) {
  gpu::AtmosphereParams p;
  std::memset(&p, 0, sizeof p);  // unused members zeroed: the bytes are hashed into the cache key
  for (int c = 0; c < 3; ++c) {
    p.rayleighScattering_per_m[c] = float(kRayleighScattering_per_m[c] * s.rayleighDensityScale);
    p.mieScattering_per_m[c] = float(kMieScattering_per_m * s.mieDensityScale);
    p.mieExtinction_per_m[c] = float(kMieExtinction_per_m * s.mieDensityScale);
    p.ozoneAbsorption_per_m[c] = float(kOzoneAbsorption_per_m[c] * s.ozoneDensityScale);
    p.groundAlbedo[c] = float(s.groundAlbedo);
    p.solarIrradiance[c] = float(kSolarIrradiance[c] * s.solarIrradianceScale);
  }
  p.bottomRadius_m = float(s.planetRadius_m);
  p.topRadius_m = float(s.planetRadius_m + s.atmosphereHeight_m);
  p.rayleighScaleHeight_m = float(s.rayleighScaleHeight_m);
  p.mieScaleHeight_m = float(s.mieScaleHeight_m);
  p.miePhaseG = float(s.miePhaseG);
  p.ozoneCenterAltitude_m = float(kOzoneCenterAltitude_m);
  p.ozoneHalfWidth_m = float(kOzoneHalfWidth_m);
  p.sunAngularRadius_rad = float(s.sunAngularRadius_deg * M_PI / 180.0);
  return p;
}

uint64_t precomputedKey(const gpu::AtmosphereParams& params, const LutSizes& sizes) {
  Hasher h;
  h.str("cumulus-atmosphere-luts").u64(kLutFormatVersion);
  // The struct is all floats with no padding holes (static_asserts in gpu_types.hpp), so its
  // bytes are a canonical encoding. The sun's angular radius only shapes per-frame output but
  // also the soft planet shadow in the tables, so it stays in.
  h.bytes(&params, sizeof params);
  for (const vk::Extent3& e : {sizes.transmittance, sizes.multiscatter, sizes.irradiance})
    h.u64(e.width).u64(e.height).u64(e.depth);
  // The compiled shaders that fill the tables: any change to their math (or to anything they
  // include) changes the key, so a stale table is never loaded after an upgrade.
  for (const char* shader : {"atmosphere/transmittance.comp", "atmosphere/multiscatter.comp", "atmosphere/irradiance.comp"}) {
    const auto words = shaders::find(shader);
    h.str(shader).bytes(words.data(), words.size_bytes());
  }
  return h.value();
}

}  // namespace cumulus::atmosphere
