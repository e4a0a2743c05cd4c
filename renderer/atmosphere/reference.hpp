#pragma once
// Double-precision CPU reference of every atmosphere table and of the sky pixel. It compiles the
// very functions the GPU runs (shaders/lib/atmosphere.glsl) with Real = double; tests compare
// the GPU's float results with it texel by texel.
#include <glm/glm.hpp>
#include <vector>

#include "atmosphere/gpu_types.hpp"
#include "atmosphere/settings.hpp"

namespace cumulus::atmosphere::ref {

struct Table {
  int width = 0, height = 0, depth = 1;
  std::vector<glm::dvec3> texels;  // x fastest, then y, then z
  Table() = default;
  Table(int w, int h, int d = 1) : width(w), height(h), depth(d), texels(size_t(w) * h * d) {}
  glm::dvec3& at(int x, int y, int z = 0) { return texels[(size_t(z) * height + y) * width + x]; }
  const glm::dvec3& at(int x, int y, int z = 0) const { return texels[(size_t(z) * height + y) * width + x]; }
  // From tightly packed float RGBA (a GPU readback), dropping alpha.
  static Table fromRgba32f(const std::vector<uint8_t>& bytes, vk::Extent3 e);
};

struct PrecomputedTables {
  Table transmittance, multiscatter, irradiance;
};

PrecomputedTables computePrecomputed(const gpu::AtmosphereParams& params, const LutSizes& sizes);
Table computeSkyView(const gpu::AtmosphereParams& params, const PrecomputedTables& t, const gpu::SkyFrameParams& frame,
                     vk::Extent3 size);
struct AerialTables {
  Table inscatter, transmittance;
};
AerialTables computeAerial(const gpu::AtmosphereParams& params, const PrecomputedTables& t,
                           const gpu::SkyFrameParams& frame, vk::Extent3 size);
// The radiance of one image pixel (centre at px, py), as the sky pass computes it.
glm::dvec3 skyPixel(const gpu::AtmosphereParams& params, const PrecomputedTables& t, const Table& skyView,
                    const gpu::SkyFrameParams& frame, double px, double py);

// Direct evaluations (no tables involved beyond transmittance), for analytic tests.
glm::dvec3 transmittanceToTopDirect(const gpu::AtmosphereParams& params, double r, double mu, int steps);

}  // namespace cumulus::atmosphere::ref
