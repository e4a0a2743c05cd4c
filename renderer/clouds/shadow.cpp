#include "clouds/shadow.hpp"

#include <algorithm>
#include <cmath>

#include "clouds/field.hpp"
#include "common/parallel.hpp"

namespace cumulus::clouds {

SunShadowMap computeSunShadowMap(const std::vector<lut::gpu::CloudParticle>& particles, glm::dvec3 toSun,
                                 glm::dvec3 cam, int size, double texel_m) {
  SunShadowMap m;
  m.size = size;
  m.texel_m = texel_m;
  const glm::dvec3 helper = std::abs(toSun.y) < 0.99 ? glm::dvec3(0.0, 1.0, 0.0) : glm::dvec3(1.0, 0.0, 0.0);
  m.axisU = glm::normalize(glm::cross(helper, toSun));
  m.axisV = glm::cross(toSun, m.axisU);
  // Snapped in world light-space coordinates, expressed relative to the camera.
  const glm::dvec2 camUV(glm::dot(cam, m.axisU), glm::dot(cam, m.axisV));
  const glm::dvec2 cornerWorld = (glm::floor(camUV / texel_m) - double(size / 2)) * texel_m;
  m.origin_m = cornerWorld - camUV;
  m.texels.assign(size_t(size) * size_t(size), glm::vec4(1.0f, 1e9f, -1e9f, 0.0f));
  // Two bands of rows, one per core: every texel still takes the particles in their order, so
  // the map is the same bytes as one thread's.
  const int bands = 2;
  parallelFor(bands, [&](int band) {
    const int rowBegin = size * band / bands, rowEnd = size * (band + 1) / bands;
    for (const auto& p : particles) {
      const glm::dvec3 c(glm::vec3(p.centre_m));
      const glm::dvec3 axes[3] = {glm::dvec3(glm::vec3(p.axisX)), glm::dvec3(glm::vec3(p.axisY)), glm::dvec3(glm::vec3(p.axisZ))};
      const double radii[3] = {p.axisX.w, p.axisY.w, p.axisZ.w};
      const double rmax = std::max({radii[0], radii[1], radii[2]});
      const glm::dvec2 cuv(glm::dot(c, m.axisU), glm::dot(c, m.axisV));
      const glm::ivec2 lo = glm::ivec2(glm::floor((cuv - rmax - m.origin_m) / texel_m));
      const glm::ivec2 hi = glm::ivec2(glm::floor((cuv + rmax - m.origin_m) / texel_m));
      if (hi.x < 0 || hi.y < rowBegin || lo.x >= size || lo.y >= rowEnd) continue;
      glm::dvec3 dq;
      for (int a = 0; a < 3; ++a) dq[a] = glm::dot(toSun, axes[a]) / radii[a];
      const double A = glm::dot(dq, dq);
      const double sigma = double(p.centre_m.w) * kMeanChordDensity;
      for (int y = std::max(lo.y, rowBegin); y <= std::min(hi.y, rowEnd - 1); ++y)
        for (int x = std::max(lo.x, 0); x <= std::min(hi.x, size - 1); ++x) {
          const glm::dvec2 uv = m.origin_m + (glm::dvec2(x, y) + 0.5) * texel_m;
          const glm::dvec3 rel = uv.x * m.axisU + uv.y * m.axisV - c;  // the sun ray's point at coordinate 0, from the centre
          glm::dvec3 q;
          for (int a = 0; a < 3; ++a) q[a] = glm::dot(rel, axes[a]) / radii[a];
          const double B = glm::dot(q, dq);
          const glm::dvec3 closest = q - dq * (B / A);
          const double disc = A * (1.0 - glm::dot(closest, closest));
          if (disc <= 0.0) continue;
          const double half = std::sqrt(disc) / A, mid = -B / A;
          glm::vec4& t = m.texels[size_t(y) * size_t(size) + size_t(x)];
          t.x *= float(std::exp(-sigma * 2.0 * half));
          t.y = std::min(t.y, float((mid - half) * 1e-3));
          t.z = std::max(t.z, float((mid + half) * 1e-3));
        }
    }
  });
  return m;
}

}  // namespace cumulus::clouds
