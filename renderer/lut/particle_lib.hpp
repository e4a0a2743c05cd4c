#pragma once
// shaders/lib/particle.glsl compiled as C++ with Real = double (the CPU side of the LUTs).
#include "shared/cloud_lut_constants.h"
#include "shared/prelude.h"

namespace cumulus::lut::ref {
CUMULUS_SHADER_TYPES(double)
#include "lib/particle.glsl"
}  // namespace cumulus::lut::ref
