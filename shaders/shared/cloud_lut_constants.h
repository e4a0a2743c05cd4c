// Reference-particle LUT sizes and parameters, shared by GLSL and C++.
#ifndef CUMULUS_SHARED_CLOUD_LUT_CONSTANTS_H
#define CUMULUS_SHARED_CLOUD_LUT_CONSTANTS_H

// Optical-depth LUT (4D): start point zenith x start azimuth x direction zenith x direction azimuth.
// Half the resolution per axis that it had (32 x 64 x 32 x 64): the chord's mean density is off
// by 0.0019 RMS (1.6 % relative; OpticalDepth.TheReferenceSizeInterpolatesTheChordsMeanDensity)
// instead of 0.0006, the default image by a relative RMSE of 0.65 %, the light against the Monte
// Carlo reference not measurably (README, "Reference-particle LUTs"), and the particle pass is
// ~13 % faster on lavapipe: its 512 KB texture stays in the caches the 8.4 MB one missed.
#define OD_START_ZENITH 16
#define OD_START_AZIMUTH 32
#define OD_DIR_ZENITH 16
#define OD_DIR_AZIMUTH 32
#define OD_SAMPLES 64             // density samples along each chord
#define OD_DENSE_THRESHOLD 0.05   // "dense": density above this (of the particle's 0..1 range)
// The 3D texture holds the d axis as blocks of (a, c) slices, OD_BLOCKS_X of them side by side
// along x and the rest stacked along z: 128 x 32 x 64 at reference size, within the 256
// texels per 3D dimension that every Vulkan device supports.
#define OD_BLOCKS_X 8

// Density volume of the reference particle, sampled by the optical-depth precompute.
#define PARTICLE_VOLUME_SIZE 64

// Scattering LUTs (4D): start zenith relative to the light x view azimuth x view zenith x density.
#define SCAT_START_ZENITH 32
#define SCAT_VIEW_AZIMUTH 64
#define SCAT_VIEW_ZENITH 16
#define SCAT_DENSITY 8
#define SCAT_MIN_OPTICAL_RADIUS 0.25   // sigma_t R of the first density level; each level doubles it

// Descriptor bindings of the reference-particle passes (set 0).
#define CLOUD_BINDING_OD 0         // sampler3D, R16_SFLOAT, packed optical-depth LUT (its mean density)
#define CLOUD_BINDING_SCAT 1       // sampler3D, R16_SFLOAT, packed single-scattering LUT
#define CLOUD_BINDING_SCAT_MULTIPLE 26  // sampler3D, R16_SFLOAT, packed multiple-scattering LUT (after shared/cloud_bindings.h's)
#define CLOUD_BINDING_PARAMS 2     // uniform ParticleRenderParams
#define CLOUD_BINDING_OUTPUT 3     // storage image rgba32f
#define CLOUD_BINDING_QUERIES 4    // tests: storage buffer of lookup coordinates
#define CLOUD_BINDING_RESULTS 5    // tests: storage buffer of lookup results
#define CLOUD_LOCAL_SIZE 8

#endif
