// Atmosphere LUT sizes, sample counts and descriptor bindings, shared by GLSL and C++.
#ifndef CUMULUS_SHARED_ATMOSPHERE_CONSTANTS_H
#define CUMULUS_SHARED_ATMOSPHERE_CONSTANTS_H

// Reference LUT sizes (tests use smaller ones; shaders read the size of the bound image).
#define ATMO_TRANSMITTANCE_W 256   // mu (view zenith cosine), Bruneton's non-linear mapping
#define ATMO_TRANSMITTANCE_H 64    // r (radius), sqrt mapping
#define ATMO_MULTISCATTER_W 32     // sun zenith cosine
#define ATMO_MULTISCATTER_H 32     // altitude
#define ATMO_IRRADIANCE_W 64       // sun zenith cosine
#define ATMO_IRRADIANCE_H 16       // altitude
#define ATMO_SKYVIEW_W 192         // azimuth from the sun, 0..pi
#define ATMO_SKYVIEW_H 108         // zenith, squeezed towards the horizon
#define ATMO_AERIAL_W 32           // screen x
#define ATMO_AERIAL_H 32           // screen y
#define ATMO_AERIAL_D 32           // distance slices

// Integration steps. Checked against 16x (transmittance) and 4x (in-scattering) the steps in
// tests/atmosphere_math_test.cpp (Transmittance.StepCountIsConverged: optical depth within
// 0.1 %; InScattering.StepCountIsConverged: radiance within the tolerance it names). The
// multiple-scattering counts follow Hillaire (2020): 64 directions, 20 steps.
#define ATMO_TRANSMITTANCE_STEPS 64
#define ATMO_MULTISCATTER_STEPS 20
#define ATMO_MULTISCATTER_DIRS_SQRT 8   // 8 x 8 = 64 directions over the sphere
// Sky view: the midpoint error goes as 1/steps^2; at 48 steps 0.33 % off 4x the steps, and over
// the whole table 0.54 % worst (0.87 % with the sun just below the horizon), 0.04 % mean off
// 1024 steps. 64 steps (0.34 % worst off 1024) cost a third more for no visible change.
#define ATMO_SKYVIEW_STEPS 48
#define ATMO_IRRADIANCE_STEPS 20
#define ATMO_IRRADIANCE_DIRS 24   // 24 x 24 nodes around the sun, ~60 % above the horizon
#define ATMO_AERIAL_SUBSTEPS 2

// Descriptor bindings (set 0) of the atmosphere passes.
#define ATMO_BINDING_PARAMS 0          // uniform AtmosphereParams
#define ATMO_BINDING_FRAME 1           // uniform SkyFrameParams
#define ATMO_BINDING_TRANSMITTANCE 2   // storage image rgba32f
#define ATMO_BINDING_MULTISCATTER 3    // storage image rgba32f
#define ATMO_BINDING_IRRADIANCE 4      // storage image rgba32f
#define ATMO_BINDING_SKYVIEW 5         // storage image rgba32f
#define ATMO_BINDING_AERIAL_INSCATTER 6      // storage image 3D rgba32f
#define ATMO_BINDING_AERIAL_TRANSMITTANCE 7  // storage image 3D rgba32f

#define ATMO_LOCAL_SIZE 8

#endif
