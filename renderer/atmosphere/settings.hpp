#pragma once
// User-facing atmosphere parameters (what a request may change) and the LUT sizes.
#include <cstdint>

#include "atmosphere/gpu_types.hpp"
#include "vk/resources.hpp"

namespace cumulus::atmosphere {

// Defaults are Earth's clear atmosphere as in Bruneton (2017) and Hillaire (2020).
struct AtmosphereSettings {
  double planetRadius_m = 6360e3;
  double atmosphereHeight_m = 100e3;
  double rayleighScaleHeight_m = 8000.0;
  double mieScaleHeight_m = 1200.0;
  double rayleighDensityScale = 1.0;  // multiplies the sea-level Rayleigh coefficients
  double mieDensityScale = 1.0;       // turbidity: multiplies Mie scattering and extinction
  double ozoneDensityScale = 1.0;
  double miePhaseG = 0.8;
  double groundAlbedo = 0.3;
  double sunAngularRadius_deg = 0.2675;
  double solarIrradianceScale = 1.0;  // multiplies the solar spectral irradiance
};

// Sea-level coefficients at 680, 550, 440 nm (Hillaire 2020, table 1; Bruneton's solar spectrum).
inline constexpr double kRayleighScattering_per_m[3] = {5.802e-6, 13.558e-6, 33.1e-6};
inline constexpr double kMieScattering_per_m = 3.996e-6;
inline constexpr double kMieExtinction_per_m = 4.440e-6;
inline constexpr double kOzoneAbsorption_per_m[3] = {0.650e-6, 1.881e-6, 0.085e-6};
inline constexpr double kSolarIrradiance[3] = {1.474, 1.8504, 1.91198};  // W m^-2 nm^-1
inline constexpr double kOzoneCenterAltitude_m = 25e3;
inline constexpr double kOzoneHalfWidth_m = 15e3;

gpu::AtmosphereParams toGpu(const AtmosphereSettings& s);

struct LutSizes {
  vk::Extent3 transmittance{ATMO_TRANSMITTANCE_W, ATMO_TRANSMITTANCE_H, 1};
  vk::Extent3 multiscatter{ATMO_MULTISCATTER_W, ATMO_MULTISCATTER_H, 1};
  vk::Extent3 irradiance{ATMO_IRRADIANCE_W, ATMO_IRRADIANCE_H, 1};
  vk::Extent3 skyView{ATMO_SKYVIEW_W, ATMO_SKYVIEW_H, 1};
  vk::Extent3 aerial{ATMO_AERIAL_W, ATMO_AERIAL_H, ATMO_AERIAL_D};
};

// Hash of everything that shapes the precomputed (per-atmosphere, not per-frame) tables: the
// parameters, the sizes, the SPIR-V of the shaders that compute them, and the layout version of
// the cached payload (bump kLutFormatVersion when the payload layout changes).
inline constexpr uint32_t kLutFormatVersion = 1;
uint64_t precomputedKey(const gpu::AtmosphereParams& params, const LutSizes& sizes);

}  // namespace cumulus::atmosphere
