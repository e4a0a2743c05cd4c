#pragma once
// The atmosphere structs of shaders/shared/atmosphere_types.h in their GPU (float, std140) form.
#include <cstddef>

#include "shared/atmosphere_constants.h"
#include "shared/prelude.h"

namespace cumulus::atmosphere::gpu {
CUMULUS_SHADER_TYPES(float)
#include "shared/atmosphere_types.h"

static_assert(sizeof(AtmosphereParams) == 128, "AtmosphereParams must match std140 (8 x 16 bytes)");
static_assert(offsetof(AtmosphereParams, bottomRadius_m) == 12);
static_assert(offsetof(AtmosphereParams, mieScattering_per_m) == 16);
static_assert(offsetof(AtmosphereParams, solarIrradiance) == 80);
static_assert(offsetof(AtmosphereParams, ozoneHalfWidth_m) == 108);
static_assert(offsetof(AtmosphereParams, sunAngularRadius_rad) == 124);
static_assert(sizeof(SkyFrameParams) == 7 * 16, "SkyFrameParams must match std140 (7 vec4)");
static_assert(offsetof(SkyFrameParams, sunDirection) == 64);
static_assert(offsetof(SkyFrameParams, aerial) == 96);
}  // namespace cumulus::atmosphere::gpu
