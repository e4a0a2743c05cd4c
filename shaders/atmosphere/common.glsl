// Declarations shared by the atmosphere passes. Before including, a pass defines
// READS_<TABLE> for each table it reads (TRANSMITTANCE, MULTISCATTER, IRRADIANCE, SKYVIEW,
// AERIAL) and USES_FRAME if it needs the per-frame parameters.
#include "shared/prelude.h"
#include "shared/atmosphere_constants.h"
#include "shared/atmosphere_types.h"

layout(std140, binding = ATMO_BINDING_PARAMS) uniform AtmosphereBlock { AtmosphereParams atmosphere; };
#ifdef USES_FRAME
layout(std140, binding = ATMO_BINDING_FRAME) uniform FrameBlock { SkyFrameParams frame; };
#endif

#ifdef READS_TRANSMITTANCE
layout(binding = ATMO_BINDING_TRANSMITTANCE, rgba32f) uniform readonly image2D transmittanceLut;
IVec2 transmittanceSize() { return imageSize(transmittanceLut); }
Vec3 fetchTransmittance(IVec2 p) { return imageLoad(transmittanceLut, p).rgb; }
#define ATMO_HAS_TRANSMITTANCE
#endif
#ifdef READS_MULTISCATTER
layout(binding = ATMO_BINDING_MULTISCATTER, rgba32f) uniform readonly image2D multiscatterLut;
IVec2 multiscatterSize() { return imageSize(multiscatterLut); }
Vec3 fetchMultiscatter(IVec2 p) { return imageLoad(multiscatterLut, p).rgb; }
#define ATMO_HAS_MULTISCATTER
#endif
#ifdef READS_IRRADIANCE
layout(binding = ATMO_BINDING_IRRADIANCE, rgba32f) uniform readonly image2D irradianceLut;
IVec2 irradianceSize() { return imageSize(irradianceLut); }
Vec3 fetchIrradiance(IVec2 p) { return imageLoad(irradianceLut, p).rgb; }
#define ATMO_HAS_IRRADIANCE
#endif
#ifdef READS_SKYVIEW
layout(binding = ATMO_BINDING_SKYVIEW, rgba32f) uniform readonly image2D skyViewLut;
IVec2 skyViewSize() { return imageSize(skyViewLut); }
Vec3 fetchSkyView(IVec2 p) { return imageLoad(skyViewLut, p).rgb; }
#define ATMO_HAS_SKYVIEW
#endif
#ifdef READS_AERIAL
layout(binding = ATMO_BINDING_AERIAL_INSCATTER, rgba32f) uniform readonly image3D aerialInscatterLut;
layout(binding = ATMO_BINDING_AERIAL_TRANSMITTANCE, rgba32f) uniform readonly image3D aerialTransmittanceLut;
IVec3 aerialSize() { return imageSize(aerialInscatterLut); }
Vec3 fetchAerialInscatter(IVec3 p) { return imageLoad(aerialInscatterLut, p).rgb; }
Vec3 fetchAerialTransmittance(IVec3 p) { return imageLoad(aerialTransmittanceLut, p).rgb; }
#define ATMO_HAS_AERIAL
#endif

#include "lib/atmosphere.glsl"
