// Bindings of the cloud passes (shaders/clouds/*), shared with renderer/clouds/cloud_pass.cpp.
// 0 and 1 are the reference-particle LUTs (shared/cloud_lut_constants.h).
#ifndef CUMULUS_SHARED_CLOUD_BINDINGS_H
#define CUMULUS_SHARED_CLOUD_BINDINGS_H
// Particle pass (both blending modes).
#define CLOUD_BINDING_PARTICLES 6            // storage buffer of CloudParticle, back to front
#define CLOUD_BINDING_FRAME 7                // uniform CloudFrameParams
#define CLOUD_BINDING_ATMOSPHERE 8           // uniform AtmosphereParams
#define CLOUD_BINDING_SKY_FRAME 9            // uniform SkyFrameParams
#define CLOUD_BINDING_TRANSMITTANCE 10       // storage images of the atmosphere's tables
#define CLOUD_BINDING_IRRADIANCE 11
#define CLOUD_BINDING_AERIAL_INSCATTER 12
#define CLOUD_BINDING_AERIAL_TRANSMITTANCE 13
#define CLOUD_BINDING_PARTICLE_LIGHT 17      // storage buffer of CloudParticleLight (written by light.comp)
#define CLOUD_BINDING_VISIBLE 22             // storage buffer: uint indices of the particles in view, in order (cull.comp)
#define CLOUD_BINDING_DRAW 23                // storage + indirect buffer: VkDrawIndirectCommand of the particle draw
#define CLOUD_CULL_GROUP 256                 // cull.comp's one workgroup
#define CLOUD_BINDING_SUN_DEPTH 24           // storage image RGBA32F: the sun depth map (lib/sun_depth.glsl)
#define CLOUD_BINDING_SUN_GRID 25            // storage image RGBA32F: a texel per node, a square per particle (light.comp; lib/sun_depth.glsl, sunGridNodeTexel)
#define CLOUD_SUN_GRID 4                     // nodes per side of a particle's grid of sun depth readings
#define CLOUD_SUN_GRID_TILES_PER_ROW 256     // particles' squares per row of the grid image (1024 texels wide)
// Volume-aware blending: the input attachments (RGBA32F; attachment i = input index i).
#define CLOUD_BINDING_LAYER_EXTENT 14        // open layer: front_m, back_m, tau, split_m (lib/volume_blend.glsl)
#define CLOUD_BINDING_LAYER_RADIANCE 15      // open layer: premultiplied radiance, tauFront
#define CLOUD_BINDING_BEHIND 16              // committed: radiance, transmittance
#define CLOUD_LAYER_ATTACHMENTS 3
// Volume-aware blending in compute (devices without rasterization-order attachment access):
// per screen tile, the particles overlapping it in back-to-front order; one invocation per pixel.
#define CLOUD_TILE_SIZE 8                    // pixels per side of a tile (= the workgroup)
#define CLOUD_BINDING_TILE_OFFSETS 18        // storage buffer: uint per tile + 1, into TILE_PARTICLES
#define CLOUD_BINDING_TILE_PARTICLES 19      // storage buffer: uint particle indices
#define CLOUD_BINDING_TILE_CLOUDS 20         // RGBA16F out: premultiplied (radiance, opacity)
#define CLOUD_BINDING_TILE_DEPTH 21          // R32F out: the nearest layer's front
// Resolve and composite (compute): storage images.
#define CLOUD_RESOLVE_EXTENT 0
#define CLOUD_RESOLVE_RADIANCE 1
#define CLOUD_RESOLVE_BEHIND 2
#define CLOUD_RESOLVE_OUT 3
#define CLOUD_RESOLVE_DEPTH 4                // R32F: distance to the nearest cloud layer's front
// The composite's workgroup: rows of 64 pixels (4-13 % faster on lavapipe than 8 x 8 tiles).
#define CLOUD_COMPOSITE_GROUP_X 64
#define CLOUD_COMPOSITE_GROUP_Y 4
#define CLOUD_COMPOSITE_SKYVIEW 0            // the atmosphere's sky-view table (the sky is computed here)
#define CLOUD_COMPOSITE_CLOUDS 1             // at the particles' resolution
#define CLOUD_COMPOSITE_OUT 2
#define CLOUD_COMPOSITE_DEPTH 3              // at the particles' resolution
#define CLOUD_COMPOSITE_ATMOSPHERE 4
#define CLOUD_COMPOSITE_FRAME 5
#define CLOUD_COMPOSITE_TRANSMITTANCE 8      // the atmosphere's transmittance table, for the sun disk
#define CLOUD_COMPOSITE_FLAT_K 7             // the flat layer from the shafts pass (CLOUD_SHAFT_FLAT_*)
#define CLOUD_COMPOSITE_FLAT_E 9
#define CLOUD_COMPOSITE_SHAFTS 10            // RGBA16F: in-scatter the clouds' shadow removes, at the shafts' resolution
// Light shafts (compute, at 1/CLOUD_SHAFT_DOWNSCALE of the output).
#define CLOUD_SHAFT_DOWNSCALE 4
#define CLOUD_SHAFT_STEPS 12
#define CLOUD_SHAFT_ATMOSPHERE 0
#define CLOUD_SHAFT_FRAME 1
#define CLOUD_SHAFT_CLOUD_FRAME 2
#define CLOUD_SHAFT_AERIAL_INSCATTER 3
#define CLOUD_SHAFT_AERIAL_TRANSMITTANCE 4
#define CLOUD_SHAFT_SHADOW 5                 // sampler2D RGBA16F: (transmittance, low_km, high_km) per sun ray
#define CLOUD_SHAFT_DEPTH 6                  // the particles' nearest-layer depth
#define CLOUD_SHAFT_OUT 7
// The distant flat layer, at the same resolution (behind = sky x (1 - K) + E, see shafts.comp).
#define CLOUD_SHAFT_COVERAGE 8               // sampler2D R16F: coverage around the camera
#define CLOUD_SHAFT_TRANSMITTANCE 9          // the atmosphere's tables, for the flat layer's light
#define CLOUD_SHAFT_IRRADIANCE 10
#define CLOUD_SHAFT_FLAT_K 11                // RGBA16F: rgb K, a 1 where the ray meets the ground
#define CLOUD_SHAFT_FLAT_E 12                // RGBA16F: rgb E
#endif
