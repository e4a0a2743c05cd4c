#pragma once
// shaders/lib/volume_blend.glsl compiled as C++ with Real = double (the CPU reference of the
// volume-aware blending that the particle pass runs per pixel).
#include "shared/prelude.h"

namespace cumulus::clouds::ref {
CUMULUS_SHADER_TYPES(double)
#include "lib/volume_blend.glsl"
}  // namespace cumulus::clouds::ref
