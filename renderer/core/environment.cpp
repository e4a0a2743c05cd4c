#include "core/environment.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/parallel.hpp"

namespace cumulus::env {

const char* toString(Face face) {
  switch (face) {
    case Face::PosX: return "+X";
    case Face::NegX: return "-X";
    case Face::PosY: return "+Y";
    case Face::NegY: return "-Y";
    case Face::PosZ: return "+Z";
    case Face::NegZ: return "-Z";
  }
  return "?";
}

// Read off OpenEXR's layout (ImfEnvmap.h's diagram; tested against Imf::CubeMap::direction).
FaceFrame faceFrame(Face face) {
  const glm::dvec3 X{1, 0, 0}, Y{0, 1, 0}, Z{0, 0, 1};
  switch (face) {
    case Face::PosX: return {X, Z, Y};
    case Face::NegX: return {-X, -Z, Y};
    case Face::PosY: return {Y, X, Z};
    case Face::NegY: return {-Y, X, -Z};
    case Face::PosZ: return {Z, -X, Y};
    case Face::NegZ: return {-Z, X, Y};
  }
  return {Z, -X, Y};
}

namespace {
double edgeCentred(double i, int size) { return size > 1 ? 2.0 * i / double(size - 1) - 1.0 : 0.0; }
}  // namespace

glm::dvec3 faceDirection(Face face, double col, double row, int size) {
  const FaceFrame f = faceFrame(face);
  return f.forward + f.right * edgeCentred(col, size) - f.up * edgeCentred(row, size);
}

FacePosition facePosition(const glm::dvec3& d, int size) {
  // The major axis picks the face; its frame's axes are signed unit axes, so the projections onto
  // them are signed components (faceFrame() spelled out, for the resampling's inner loop).
  const glm::dvec3 a = glm::abs(d);
  Face face;
  double depth, right, up;
  // Ties (directions on a cube edge) go to the first face in X, Y, Z order; both faces hold the
  // edge's pixels, so either gives the same sample.
  if (a.x >= a.y && a.x >= a.z) {
    face = d.x >= 0.0 ? Face::PosX : Face::NegX;
    depth = a.x, right = d.x >= 0.0 ? d.z : -d.z, up = d.y;
  } else if (a.y >= a.z) {
    face = d.y >= 0.0 ? Face::PosY : Face::NegY;
    depth = a.y, right = d.x, up = d.y >= 0.0 ? d.z : -d.z;
  } else {
    face = d.z >= 0.0 ? Face::PosZ : Face::NegZ;
    depth = a.z, right = d.z >= 0.0 ? -d.x : d.x, up = d.y;
  }
  const double scale = 0.5 * double(std::max(size - 1, 0)) / depth;
  const double half = 0.5 * double(std::max(size - 1, 0));
  return {face, half + right * scale, half - up * scale};
}

glm::dvec3 latLongDirection(double x, double y, int width, int height) {
  const double latitude = height > 1 ? -kPi * (y / double(height - 1) - 0.5) : 0.0;
  const double longitude = width > 1 ? -2.0 * kPi * (x / double(width - 1) - 0.5) : 0.0;
  return {std::sin(longitude) * std::cos(latitude), std::sin(latitude), std::cos(longitude) * std::cos(latitude)};
}

glm::dvec2 latLongPosition(const glm::dvec3& d, int width, int height) {
  const double horizontal = std::hypot(d.x, d.z);
  const double latitude = std::atan2(d.y, horizontal);
  const double longitude = horizontal > 0.0 ? std::atan2(d.x, d.z) : 0.0;
  return {(longitude / (-2.0 * kPi) + 0.5) * double(width - 1), (latitude / -kPi + 0.5) * double(height - 1)};
}

glm::dmat3 worldFromEnv(double heading_deg) {
  const glm::dvec3 forward = directionFromAzimuthElevation(heading_deg, 0.0);
  const double h = radians(heading_deg);
  const glm::dvec3 right{std::cos(h), 0.0, std::sin(h)};
  return glm::dmat3(-right, glm::dvec3(0.0, 1.0, 0.0), forward);  // columns: env X, Y, Z
}

glm::vec4 sampleCube(const image::FloatImage& strip, const glm::dvec3& direction) {
  const int size = strip.width;
  const FacePosition p = facePosition(direction, size);
  // Clamped to the face: its border pixels lie on the cube's edges, so nothing lies beyond them.
  const double maxPos = double(size - 1);
  const double col = std::clamp(p.col, 0.0, maxPos), row = std::clamp(p.row, 0.0, maxPos);
  const int c0 = std::min(int(col), size - 1), r0 = std::min(int(row), size - 1);
  const int c1 = std::min(c0 + 1, size - 1), r1 = std::min(r0 + 1, size - 1);
  const float fc = float(col - c0), fr = float(row - r0);
  const int y0 = int(p.face) * size;
  auto at = [&](int c, int r) {
    const float* v = strip.pixel(c, y0 + r);
    return glm::vec4(v[0], v[1], v[2], v[3]);
  };
  const glm::vec4 top = at(c0, r0) * (1.0f - fc) + at(c1, r0) * fc;
  const glm::vec4 bottom = at(c0, r1) * (1.0f - fc) + at(c1, r1) * fc;
  return top * (1.0f - fr) + bottom * fr;
}

int panoramaFaceSize(int width) {
  // Face centre pitch 2 / (N - 1) rad against the panorama's 2 pi / (width - 1).
  return std::max(2, int(std::ceil(double(width - 1) / kPi)) + 1);
}

image::FloatImage resampleLatLong(const image::FloatImage& strip, int width, int height) {
  image::FloatImage out(width, height);
  constexpr double kTap[2] = {-0.25, 0.25};
  // The taps' longitudes and latitudes repeat along rows and columns: their sines and cosines are
  // tabulated once (latLongDirection's formula, term by term).
  std::vector<double> sinLon(2 * size_t(width)), cosLon(2 * size_t(width));
  for (int x = 0; x < width; ++x)
    for (int t = 0; t < 2; ++t) {
      const glm::dvec3 d = latLongDirection(x + kTap[t], 0.5 * (height - 1), width, height);  // on the equator
      sinLon[2 * size_t(x) + t] = d.x;
      cosLon[2 * size_t(x) + t] = d.z;
    }
  parallelFor(height, [&](int y) {
    double sinLat[2], cosLat[2];
    for (int t = 0; t < 2; ++t) {
      const glm::dvec3 d = latLongDirection(0.5 * (width - 1), y + kTap[t], width, height);  // longitude 0
      sinLat[t] = d.y;
      cosLat[t] = d.z;
    }
    for (int x = 0; x < width; ++x) {
      glm::vec4 sum(0.0f);
      for (int ty = 0; ty < 2; ++ty)
        for (int tx = 0; tx < 2; ++tx) {
          const size_t i = 2 * size_t(x) + tx;
          sum += sampleCube(strip, {sinLon[i] * cosLat[ty], sinLat[ty], cosLon[i] * cosLat[ty]});
        }
      float* o = out.pixel(x, y);
      for (int c = 0; c < 4; ++c) o[c] = sum[c] * 0.25f;
    }
  });
  return out;
}

}  // namespace cumulus::env
