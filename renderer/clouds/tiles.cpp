#include "clouds/tiles.hpp"

#include <algorithm>
#include <cmath>

namespace cumulus::clouds {
namespace {
// A tile range [x0, x1) x [y0, y1); empty when x0 >= x1.
struct TileRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The screen interval [lo, hi] in NDC along one axis (clip row `row` over clip w) of the
// ellipsoid: planes through the camera, row - u * w = 0, tangent to it. With the dual quadric
// Q* = [[A - c c^T, -c], [-c^T, -1]] (A = sum of r_i^2 a_i a_i^T, c the centre) a plane pi is
// tangent iff pi^T Q* pi = 0, a quadratic in u. False when the ellipsoid reaches the camera
// plane (w = 0), where the projection is unbounded.
bool ndcInterval(const glm::dmat4& dual, const glm::dvec4& row, const glm::dvec4& wRow, double* lo, double* hi) {
  const double a = glm::dot(wRow, dual * wRow);
  const double b = glm::dot(row, dual * wRow);
  const double c = glm::dot(row, dual * row);
  if (a >= 0.0) return false;
  const double disc = b * b - a * c;
  if (disc < 0.0) return false;
  const double r0 = (b + std::sqrt(disc)) / a, r1 = (b - std::sqrt(disc)) / a;
  *lo = std::min(r0, r1);
  *hi = std::max(r0, r1);
  return true;
}

TileRect tilesOf(const lut::gpu::CloudParticle& p, const glm::dmat4& clipFromView, glm::ivec2 size, int tileSize,
                 int tilesX, int tilesY) {
  const glm::dvec3 centre(glm::vec3(p.centre_m));
  glm::dmat3 shape(0.0);
  for (const glm::vec4& axis : {p.axisX, p.axisY, p.axisZ}) {
    const glm::dvec3 a = glm::dvec3(glm::vec3(axis));
    shape += glm::outerProduct(a, a) * (double(axis.w) * double(axis.w));
  }
  glm::dmat4 dual(0.0);
  const glm::dmat3 top = shape - glm::outerProduct(centre, centre);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) dual[i][j] = top[i][j];
  for (int i = 0; i < 3; ++i) dual[3][i] = dual[i][3] = -centre[i];
  dual[3][3] = -1.0;
  auto row = [&](int r) { return glm::dvec4(clipFromView[0][r], clipFromView[1][r], clipFromView[2][r], clipFromView[3][r]); };
  // Wholly behind the camera: nothing. Its nearest point along the view axis is w_centre - extent.
  const glm::dvec4 w = row(3);
  const double wCentre = glm::dot(w, glm::dvec4(centre, 1.0));
  const double wExtent = std::sqrt(std::max(glm::dot(glm::dvec3(w), shape * glm::dvec3(w)), 0.0));
  if (wCentre + wExtent <= 0.0) return {};
  double x0, x1, y0, y1;
  if (!ndcInterval(dual, row(0), w, &x0, &x1) || !ndcInterval(dual, row(1), w, &y0, &y1)) return {0, 0, tilesX, tilesY};
  if (x1 < -1.0 || x0 > 1.0 || y1 < -1.0 || y0 > 1.0) return {};
  auto px = [](double ndc, int n) { return (std::clamp(ndc, -1.0, 1.0) * 0.5 + 0.5) * n; };
  TileRect r;
  r.x0 = std::clamp(int(std::floor(px(x0, size.x))) / tileSize, 0, tilesX - 1);
  r.x1 = std::clamp(int(std::floor(px(x1, size.x))) / tileSize + 1, 1, tilesX);
  r.y0 = std::clamp(int(std::floor(px(y0, size.y))) / tileSize, 0, tilesY - 1);
  r.y1 = std::clamp(int(std::floor(px(y1, size.y))) / tileSize + 1, 1, tilesY);
  return r;
}
}  // namespace

TileLists binParticles(const std::vector<lut::gpu::CloudParticle>& particles, const glm::mat4& clipFromView,
                       glm::ivec2 size, int tileSize) {
  TileLists t;
  t.tilesX = (size.x + tileSize - 1) / tileSize;
  t.tilesY = (size.y + tileSize - 1) / tileSize;
  const size_t tiles = size_t(t.tilesX) * size_t(t.tilesY);
  std::vector<TileRect> rects(particles.size());
  std::vector<uint32_t> count(tiles + 1, 0);
  for (size_t i = 0; i < particles.size(); ++i) {
    rects[i] = tilesOf(particles[i], glm::dmat4(clipFromView), size, tileSize, t.tilesX, t.tilesY);
    for (int y = rects[i].y0; y < rects[i].y1; ++y)
      for (int x = rects[i].x0; x < rects[i].x1; ++x) ++count[size_t(y * t.tilesX + x)];
  }
  t.offsets.assign(tiles + 1, 0);
  for (size_t k = 0; k < tiles; ++k) t.offsets[k + 1] = t.offsets[k] + count[k];
  t.particles.resize(t.offsets[tiles]);
  std::vector<uint32_t> next(t.offsets.begin(), t.offsets.end() - 1);
  // In particle order, so each tile's list stays back to front.
  for (size_t i = 0; i < particles.size(); ++i)
    for (int y = rects[i].y0; y < rects[i].y1; ++y)
      for (int x = rects[i].x0; x < rects[i].x1; ++x) t.particles[next[size_t(y * t.tilesX + x)]++] = uint32_t(i);
  return t;
}

}  // namespace cumulus::clouds
