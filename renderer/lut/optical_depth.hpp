#pragma once
// The optical-depth LUT of the reference particle (see shaders/lib/particle.glsl for its axes).
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "lut/particle.hpp"

namespace cumulus::lut {

struct OpticalDepthLut {
  glm::ivec4 size{0};             // (a, b, c, d)
  std::vector<glm::vec2> texels;  // (mean density along the chord, fraction before the first dense sample); a fastest

  size_t index(int a, int b, int c, int d) const {
    return ((size_t(d) * size.z + c) * size.y + b) * size_t(size.x) + a;
  }
  // Quadrilinear interpolation at normalised coordinates (a and c clamped to the texel
  // centres, b and d periodic): the CPU counterpart of the GPU's packed lookup.
  glm::dvec2 interpolate(glm::dvec4 unit) const;
  // The mean densities as half floats (R16_SFLOAT) in the packed 3D layout of odPackedTexel(): what
  // the GPU samples. The shading reads only the mean density; one channel halved the texture (16.8 -> 8.4 MB
  // at the former 32 x 64 x 32 x 64), which on lavapipe saved cache misses (particle pass ~15 %
  // faster); at 16 x 32 x 16 x 32 it is 512 KB.
  std::vector<uint16_t> packedMeanDensityHalf() const;
};

// Marches every chord through the density volume with `samples` midpoint samples.
OpticalDepthLut computeOpticalDepth(const DensityVolume& volume, glm::ivec4 size, int samples);

}  // namespace cumulus::lut
