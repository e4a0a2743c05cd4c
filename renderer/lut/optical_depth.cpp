#include "lut/optical_depth.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/packing.hpp>

#include "common/parallel.hpp"
#include "lut/particle_lib.hpp"

namespace cumulus::lut {

OpticalDepthLut computeOpticalDepth(const DensityVolume& volume, glm::ivec4 size, int samples) {
  OpticalDepthLut lut;
  lut.size = size;
  lut.texels.resize(size_t(size.x) * size.y * size.z * size.w);
  parallelFor(size.w, [&](int d) {
        for (int c = 0; c < size.z; ++c)
          for (int b = 0; b < size.y; ++b)
            for (int a = 0; a < size.x; ++a) {
              const glm::dvec4 angles = ref::odTexelAngles(glm::ivec4(a, b, c, d), size);
              const glm::dvec3 start = ref::unitSphereDirection(angles.x, angles.y);
              const glm::dvec3 dir = ref::odRayDirection(angles.x, angles.y, angles.z, angles.w);
              const double chord = 2.0 * std::cos(angles.z);
              const double dt = chord / samples;
              double sum = 0.0;
              int firstDense = samples;
              for (int i = 0; i < samples; ++i) {
                const double rho = volume.sample(start + dir * ((i + 0.5) * dt));
                sum += rho;
                if (firstDense == samples && rho > OD_DENSE_THRESHOLD) firstDense = i;
              }
              // Quantised to UNORM16 here, as the GPU and the cache hold them: computed and
              // loaded tables are then the same bits.
              auto q = [](double v) { return float(std::lround(std::clamp(v, 0.0, 1.0) * 65535.0) / 65535.0); };
              lut.texels[lut.index(a, b, c, d)] = glm::vec2(q(sum / samples), q(double(firstDense) / samples));
            }
  });
  return lut;
}

glm::dvec2 OpticalDepthLut::interpolate(glm::dvec4 unit) const {
  // Texel-space coordinates; a and c clamp at the outer texel centres, b and d wrap.
  const glm::dvec4 t = unit * glm::dvec4(size) - 0.5;
  const glm::dvec4 f = glm::floor(t);
  const glm::dvec4 w = t - f;
  auto clampi = [](int i, int n) { return std::clamp(i, 0, n - 1); };
  auto wrapi = [](int i, int n) { return ((i % n) + n) % n; };
  glm::dvec2 sum(0.0);
  for (int corner = 0; corner < 16; ++corner) {
    const int da = corner & 1, db = (corner >> 1) & 1, dc = (corner >> 2) & 1, dd = (corner >> 3) & 1;
    // a and c: clamped like the GPU, which clamps the coordinate itself half a texel inside.
    const double ta = std::clamp(t.x, 0.0, double(size.x - 1)), tc = std::clamp(t.z, 0.0, double(size.z - 1));
    const double fa = ta - std::floor(ta), fc = tc - std::floor(tc);
    const double weight = (da ? fa : 1.0 - fa) * (db ? w.y : 1.0 - w.y) * (dc ? fc : 1.0 - fc) * (dd ? w.w : 1.0 - w.w);
    const int ia = clampi(int(std::floor(ta)) + da, size.x), ic = clampi(int(std::floor(tc)) + dc, size.z);
    const int ib = wrapi(int(f.y) + db, size.y), id = wrapi(int(f.w) + dd, size.w);
    sum += weight * glm::dvec2(texels[index(ia, ib, ic, id)]);
  }
  return sum;
}

std::vector<uint16_t> OpticalDepthLut::packedMeanDensityHalf() const {
  const glm::ivec3 ps = ref::odPackedSize(size);
  std::vector<uint16_t> out(size_t(ps.x) * ps.y * ps.z);
  for (int d = 0; d < size.w; ++d)
    for (int c = 0; c < size.z; ++c)
      for (int b = 0; b < size.y; ++b)
        for (int a = 0; a < size.x; ++a) {
          const glm::ivec3 p = ref::odPackedTexel(glm::ivec4(a, b, c, d), size);
          out[(size_t(p.z) * ps.y + p.y) * ps.x + p.x] = glm::packHalf1x16(texels[index(a, b, c, d)].x);
        }
  return out;
}

}  // namespace cumulus::lut
