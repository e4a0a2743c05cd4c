// Declarations of the cloud particle pass: the reference-particle LUTs, the particles, the
// per-frame parameters and the atmosphere (for sunlight, skylight and aerial perspective).
#include "lut/common.glsl"
#include "lib/diffusion.glsl"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"

#include "shared/cloud_bindings.h"

layout(std430, binding = CLOUD_BINDING_PARTICLES) readonly buffer Particles { CloudParticle particles[]; };
layout(std140, binding = CLOUD_BINDING_FRAME) uniform CloudFrame { CloudFrameParams cloudFrame; };
layout(std140, binding = CLOUD_BINDING_ATMOSPHERE) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
layout(std140, binding = CLOUD_BINDING_SKY_FRAME) uniform SkyFrameBlock { SkyFrameParams frame; };
layout(binding = CLOUD_BINDING_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
layout(binding = CLOUD_BINDING_IRRADIANCE, rgba32f) uniform readonly image2D irradianceLut;
layout(binding = CLOUD_BINDING_AERIAL_INSCATTER, rgba32f) uniform readonly image3D aerialInscatterLut;
layout(binding = CLOUD_BINDING_AERIAL_TRANSMITTANCE, rgba32f) uniform readonly image3D aerialTransmittanceLut;
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
IVec2 irradianceSize() { return imageSize(irradianceLut); }
Vec3 fetchIrradiance(IVec2 p) { return imageLoad(irradianceLut, p).rgb; }
IVec3 aerialSize() { return imageSize(aerialInscatterLut); }
Vec3 fetchAerialInscatter(IVec3 p) { return imageLoad(aerialInscatterLut, p).rgb; }
Vec3 fetchAerialTransmittance(IVec3 p) { return imageLoad(aerialTransmittanceLut, p).rgb; }
#define ATMO_HAS_TRANSMITTANCE
#define ATMO_HAS_IRRADIANCE
#define ATMO_HAS_AERIAL
#include "lib/atmosphere.glsl"
