#pragma once
// shaders/lib/silhouette.glsl compiled as C++ with Real = double (the particles' billowed
// outlines, which the particle shaders evaluate per pixel).
#include "shared/prelude.h"

namespace cumulus::clouds::outline {
CUMULUS_SHADER_TYPES(double)
#include "lib/hash.glsl"
#include "lib/silhouette.glsl"
}  // namespace cumulus::clouds::outline
