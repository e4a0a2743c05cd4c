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
