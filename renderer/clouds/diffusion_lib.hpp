#pragma once
// shaders/lib/diffusion.glsl compiled as C++ with Real = double (the CPU side of the light that
// diffuses between cloud particles, which the particle shaders evaluate per pixel).
#include "shared/prelude.h"

namespace cumulus::clouds::ref {
CUMULUS_SHADER_TYPES(double)
#include "lib/diffusion.glsl"
}  // namespace cumulus::clouds::ref
