// The environment-map layouts (core/environment) against OpenEXR's own definition of them
// (Imf::CubeMap and Imf::LatLongMap, which EXR viewers use to read an "envmap" file), and the
// panorama resampling against analytic functions of direction.
#include <gtest/gtest.h>

#include <random>

#include <ImfEnvmap.h>

#include "core/environment.hpp"

namespace cumulus {
namespace {

using env::Face;

// OpenEXR computes in float: its directions and positions carry ~1e-7 relative error.
constexpr double kImfFloatTolerance = 2e-6;

glm::dvec3 normalised(const glm::dvec3& d) { return d / glm::length(d); }

TEST(Environment, CubeFacesMatchOpenExr) {
  for (int size : {2, 5, 16}) {
    const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(size - 1, 6 * size - 1));
    for (int f = 0; f < env::kFaceCount; ++f) {
      const auto face = Imf::CubeMapFace(f);
      const Imath::Box2i faceWindow = Imf::CubeMap::dataWindowForFace(face, window);
      EXPECT_EQ(faceWindow.min.y, f * size) << "faces stacked top to bottom in +X,-X,+Y,-Y,+Z,-Z order";
      for (int a = 0; a < size; ++a)
        for (int b = 0; b < size; ++b) {
          const Imath::V2f inFace{float(a), float(b)};
          const Imath::V2f pixel = Imf::CubeMap::pixelPosition(face, window, inFace);
          const Imath::V3f imf = Imf::CubeMap::direction(face, window, inFace);
          const glm::dvec3 ours = env::faceDirection(Face(f), pixel.x, pixel.y - faceWindow.min.y, size);
          const glm::dvec3 expected = normalised({imf.x, imf.y, imf.z});
          EXPECT_LT(glm::length(normalised(ours) - expected), kImfFloatTolerance)
              << env::toString(Face(f)) << " size " << size << " pixel " << pixel.x << "," << pixel.y;
        }
    }
  }
}

TEST(Environment, EveryFaceIsSeenFromInsideNotMirrored) {
  for (int f = 0; f < env::kFaceCount; ++f) {
    const env::FaceFrame fr = env::faceFrame(Face(f));
    EXPECT_EQ(glm::cross(fr.forward, fr.up), fr.right) << env::toString(Face(f));
  }
}

TEST(Environment, FacePositionInvertsFaceDirection) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n;
  const int size = 64;
  for (int i = 0; i < 10000; ++i) {
    const glm::dvec3 d = normalised({n(rng), n(rng), n(rng)});
    const env::FacePosition p = env::facePosition(d, size);
    ASSERT_GE(p.col, 0.0);
    ASSERT_LE(p.col, size - 1.0);
    ASSERT_GE(p.row, 0.0);
    ASSERT_LE(p.row, size - 1.0);
    EXPECT_LT(glm::length(normalised(env::faceDirection(p.face, p.col, p.row, size)) - d), 1e-12);
  }
}

TEST(Environment, LatLongMatchesOpenExr) {
  const int width = 64, height = 32;
  const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(width - 1, height - 1));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const Imath::V3f imf = Imf::LatLongMap::direction(window, Imath::V2f(float(x), float(y)));
      const glm::dvec3 ours = env::latLongDirection(x, y, width, height);
      EXPECT_LT(glm::length(ours - normalised({imf.x, imf.y, imf.z})), kImfFloatTolerance) << x << "," << y;
      if (y == 0 || y == height - 1 || x == 0 || x == width - 1) continue;  // the poles and the +-180 deg seam
      const Imath::V2f back = Imf::LatLongMap::pixelPosition(window, imf);
      const glm::dvec2 ourBack = env::latLongPosition(ours, width, height);
      EXPECT_NEAR(ourBack.x, back.x, 1e-4);
      EXPECT_NEAR(ourBack.y, back.y, 1e-4);
      EXPECT_NEAR(ourBack.x, x, 1e-9);
      EXPECT_NEAR(ourBack.y, y, 1e-9);
    }
}

TEST(Environment, TheFrameFollowsTheHeading) {
  // Env +Z at the horizon along the heading, +Y up, +X to the left; a proper rotation.
  const glm::dmat3 north = env::worldFromEnv(0.0);
  EXPECT_LT(glm::length(north * glm::dvec3(0, 0, 1) - glm::dvec3(0, 0, -1)), 1e-12);   // north
  EXPECT_LT(glm::length(north * glm::dvec3(1, 0, 0) - glm::dvec3(-1, 0, 0)), 1e-12);   // west
  EXPECT_LT(glm::length(north * glm::dvec3(0, 1, 0) - glm::dvec3(0, 1, 0)), 1e-12);    // up
  const glm::dmat3 east = env::worldFromEnv(90.0);
  EXPECT_LT(glm::length(east * glm::dvec3(0, 0, 1) - glm::dvec3(1, 0, 0)), 1e-12);
  EXPECT_LT(glm::length(east * glm::dvec3(1, 0, 0) - glm::dvec3(0, 0, -1)), 1e-12);  // left of east: north
  EXPECT_NEAR(glm::determinant(east), 1.0, 1e-12);
}

// A cube strip whose pixels hold fn(direction).
template <class Fn>
image::FloatImage stripOf(int size, Fn fn) {
  image::FloatImage strip(size, 6 * size);
  for (int f = 0; f < 6; ++f)
    for (int r = 0; r < size; ++r)
      for (int c = 0; c < size; ++c) {
        const glm::dvec3 v = fn(normalised(env::faceDirection(Face(f), c, r, size)));
        float* p = strip.pixel(c, f * size + r);
        p[0] = float(v.x), p[1] = float(v.y), p[2] = float(v.z), p[3] = 1.0f;
      }
  return strip;
}

TEST(Environment, PanoramaOfASmoothFieldHasNoSeams) {
  // A field smooth over the sphere: sampled through the cube, the panorama reproduces it to the
  // bilinear interpolation's error everywhere, the faces' borders included (a face turned or
  // flipped would put a border's error at the field's full range, ~1).
  auto field = [](const glm::dvec3& d) { return glm::dvec3(0.5 + 0.5 * d.x, 0.5 + 0.5 * d.y, 0.5 + 0.25 * d.z * d.x); };
  const int width = 256, height = 128;
  const image::FloatImage strip = stripOf(env::panoramaFaceSize(width), field);
  const image::FloatImage pano = env::resampleLatLong(strip, width, height);
  // Bilinear error of a field with curvature ~1 over pixels of ~1/40 rad, plus the 4-tap box of
  // +-1/4 pixel: both below 1e-3.
  constexpr double kSmoothFieldTolerance = 1e-3;
  double worst = 0.0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      glm::dvec3 expected(0.0);
      for (double ty : {-0.25, 0.25})
        for (double tx : {-0.25, 0.25}) expected += 0.25 * field(normalised(env::latLongDirection(x + tx, y + ty, width, height)));
      const float* p = pano.pixel(x, y);
      worst = std::max(worst, glm::length(glm::dvec3(p[0], p[1], p[2]) - expected));
      EXPECT_EQ(p[3], 1.0f);
    }
  EXPECT_LT(worst, kSmoothFieldTolerance);
  std::printf("smooth field through the cube: worst error %.2g\n", worst);
}

TEST(Environment, ResamplingKeepsAConstantAndTheWrapColumns) {
  const image::FloatImage strip = stripOf(9, [](const glm::dvec3&) { return glm::dvec3(0.25, 0.5, 2.0); });
  const image::FloatImage pano = env::resampleLatLong(strip, 32, 16);
  for (size_t i = 0; i < pano.rgba.size(); i += 4) {
    ASSERT_FLOAT_EQ(pano.rgba[i], 0.25f);
    ASSERT_FLOAT_EQ(pano.rgba[i + 1], 0.5f);
    ASSERT_FLOAT_EQ(pano.rgba[i + 2], 2.0f);
  }
  // Longitude +180 and -180 deg (the first and last columns) are the same directions.
  auto field = [](const glm::dvec3& d) { return glm::dvec3(d.x * d.x, d.z, d.y); };
  const image::FloatImage p2 = env::resampleLatLong(stripOf(33, field), 64, 32);
  for (int y = 0; y < 32; ++y)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p2.pixel(0, y)[c], p2.pixel(63, y)[c], 2e-3) << y;
}

TEST(Environment, PanoramaFaceSizeIsNoCoarserThanThePanorama) {
  for (int width : {4, 256, 1000, 4096}) {
    const int n = env::panoramaFaceSize(width);
    EXPECT_LE(2.0 / (n - 1), 2.0 * kPi / (width - 1)) << width;
    if (n > 2) EXPECT_GT(2.0 / (n - 2), 2.0 * kPi / (width - 1)) << width << ": not needlessly finer";
    else EXPECT_EQ(width, 4) << "the smallest face only for the smallest panorama";
  }
}

}  // namespace
}  // namespace cumulus
