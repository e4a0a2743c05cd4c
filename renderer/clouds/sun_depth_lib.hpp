#pragma once
// shaders/lib/sun_depth.glsl compiled as C++ with Real = double (the sun depth map's knots,
// which the CPU builds and the particle shaders read at each particle's grid of nodes).
#include "shared/prelude.h"
#include "shared/cloud_bindings.h"

namespace cumulus::clouds::sundepth {
CUMULUS_SHADER_TYPES(double)
#include "lib/hash.glsl"
#include "lib/silhouette.glsl"
#include "lib/sun_depth.glsl"
}  // namespace cumulus::clouds::sundepth
