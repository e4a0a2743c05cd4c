// Reference-particle structs shared by GLSL and C++ (no include guard: see prelude.h). Vec4
// members only, so std140 and the C++ float layout agree (static_asserts in
// renderer/lut/cloud_lut_gpu.hpp).
struct ParticleRenderParams {
  Vec4 cameraPosition_m;  // xyz; w = 1 perspective, 0 orthographic
  Vec4 cameraForward;     // xyz unit
  Vec4 cameraRight;       // xyz unit, image +x
  Vec4 cameraUp;          // xyz unit, image up
  Vec4 projection;        // perspective: x = tan(hfov/2), y = tan(vfov/2); orthographic: half width, half height in m; z, w = width, height px
  Vec4 sphere;            // xyz centre in m, w radius in m
  Vec4 medium;            // x = sigma_t per m, y = g of the sun's phase, z = phase model (0 HG, 1 Cornette-Shanks), w = optical radius of LUT level 0
  Vec4 toSun;             // xyz unit direction towards the sun
  Vec4 scatSize;          // scattering LUT size (start zenith, view azimuth, view zenith, levels)
};

// One cloud particle: an ellipsoid with axes axisX/Y/Z (unit, world) and radii in their w,
// centred at centre_m (relative to the camera, so float keeps centimetres at 50 km).
struct CloudParticle {
  Vec4 centre_m;  // xyz camera-relative; w = extinction sigma_t per m (density x fade weight)
  Vec4 axisX;     // xyz unit; w = radius in m
  Vec4 axisY;     // xyz unit, the local vertical; w = radius in m
  Vec4 axisZ;     // xyz unit; w = radius in m
  Vec4 extra;     // x = rotation about the vertical (rad), y = flat-base cut in unit-sphere y, z, w = optical depth of the other particles towards and away from the sun (the test medium: w is its source)
  Vec4 column;    // x, y = optical depth of the other particles above and below (skylight, ground light); z = seed of the outline's noise (lib/silhouette.glsl, an integer below 2^24); w = the diffuse light's factor per unit area of the cloud (slabExitFactor)
};

// The light reaching one particle and the air in front of it, evaluated once per particle
// (clouds/light.comp) for every pixel the particle covers.
struct CloudParticleLight {
  Vec4 sun;                  // rgb: solar irradiance x transmittance at the particle; a: occlusion
  Vec4 ambient;              // rgb: isotropic ambient radiance
  Vec4 aerialTransmittance;  // rgb: of the air between the camera and the particle
  Vec4 aerialInscatter;      // rgb
  Vec4 scattering;           // x: the multiple-scattering LUT over the disc the camera sees, per unit opacity; y: the
                             // rate at which the diffusing light leaves the cloud's sides, per unit optical depth
                             // towards the sun (lib/diffusion.glsl, lateralLeakRate); z, w: its extent across the sun
                             // (lib/sun_depth.glsl, sunGridExtent), for its grid of sun depth readings
};

// Per-frame inputs of the cloud particle pass.
struct CloudFrameParams {
  Vec4 clipFromView0;  // rows 0..3 of the camera-relative view-projection matrix (column-major
  Vec4 clipFromView1;  // mat4 in GLSL: these are its columns)
  Vec4 clipFromView2;
  Vec4 clipFromView3;
  Vec4 toSun;          // xyz unit towards the sun; w = g of the sun's phase
  Vec4 lut;            // x = scattering optical radius of level 0, y = ambient scale, z = 1: test medium, w = a particle-pass pixel's angle (rad)
  Vec4 scatSize;       // scattering LUT size
  Vec4 odSize;         // optical-depth LUT size
  // The distant flat layer (clouds/shafts.comp), taking over from the particles.
  Vec4 flatLayer;      // x = altitude of its middle (m), y = vertical optical thickness of a cloud, z = 1: on, w = fill fraction
  Vec4 flatFade;       // x, y = distances (m) over which the particles fade out and the layer in; z = the coverage beyond coverageMap
  Vec4 coverageMap;    // xy = world (x, z) of the coverage texture's corner (m), z = texel size (m), w = texels per side
  // Light shafts (clouds/shafts.comp): the light-space shadow map of the clouds.
  Vec4 shadowAxisU;    // xyz unit, orthogonal to the sun; w = u of the map's corner (m, camera-relative)
  Vec4 shadowAxisV;    // xyz unit; w = v of the corner
  Vec4 shafts;         // x = texel size (m), y = texels per side, z = 1: on, w = strength
  // Light diffusing between the particles (lib/diffusion.glsl).
  Vec4 diffusion;      // x = asymmetry g it is scaled with, y = mean chord density of a particle
  // The sun depth map (lib/sun_depth.glsl), on the shadow map's axes.
  Vec4 sunDepth;       // xy = (u, v) of the map's corner (m, camera-relative), z = texel size (m), w = texels per side (0: off)
  Vec4 sunDepthFar;    // the coarser map beyond it, the same way (as many texels per side; w = 0: off)
};
