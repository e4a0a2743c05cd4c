// Atmosphere structs shared by GLSL and C++. Deliberately without an include guard: C++
// includes it once per precision namespace (see prelude.h). Every member is a Vec3 followed by
// a Real, or a Vec4, so std140 and the C++ float layout agree (checked by static_asserts in
// renderer/atmosphere/gpu_types.hpp).

// Physical description of the atmosphere. Coefficients are per metre at the three wavelengths
// Cumulus renders (680, 550, 440 nm for R, G, B).
struct AtmosphereParams {
  Vec3 rayleighScattering_per_m;  Real bottomRadius_m;          // ground radius
  Vec3 mieScattering_per_m;       Real topRadius_m;             // top of the atmosphere
  Vec3 mieExtinction_per_m;       Real rayleighScaleHeight_m;
  Vec3 ozoneAbsorption_per_m;     Real mieScaleHeight_m;
  Vec3 groundAlbedo;              Real miePhaseG;
  Vec3 solarIrradiance;           Real ozoneCenterAltitude_m;   // W m^-2 nm^-1 at the top
  Vec3 unused0;                   Real ozoneHalfWidth_m;        // ozone: tent profile
  Vec3 unused1;                   Real sunAngularRadius_rad;
};

// Per-frame inputs of the sky-view, aerial-perspective and sky passes. World frame: Y up,
// planet centre at (0, -bottomRadius_m, 0).
struct SkyFrameParams {
  Vec4 cameraPosition_m;   // xyz world position
  Vec4 cameraForward;      // xyz unit view direction
  Vec4 cameraRight;        // xyz unit, image +x
  Vec4 cameraUp;           // xyz unit, image up
  Vec4 sunDirection;       // xyz unit, towards the sun
  Vec4 projection;         // x = tan(horizontal fov / 2), y = tan(vertical fov / 2), z = width px, w = height px
  Vec4 aerial;             // x = max distance of the aerial-perspective volume in m
};
