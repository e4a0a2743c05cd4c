#pragma once
// Environment maps: OpenEXR's cube-map and latitude-longitude layouts, as pure functions of
// directions and pixel positions (the renderer uses them to render the faces and resample the
// panorama; the tests check them against OpenEXR's own Imf::CubeMap and Imf::LatLongMap).
//
// The environment frame is OpenEXR's: +Y up, latitude-longitude centre (longitude 0) along +Z,
// +X to its left (longitude +90 deg), seen from inside. Cumulus attaches it to the camera's
// heading: env +Z looks along camera.heading_deg at the horizon (north by default), env +Y is the
// world's up, env +X the direction 90 deg to the left of the heading (west by default).
//
// Both OpenEXR layouts put pixel centres on the edges of their domain: a cube face's first and
// last pixel columns lie exactly on the cube's edges (they are shared with the adjacent faces) and
// a panorama's first and last columns both lie at longitude +-180 deg; the poles are its first
// and last rows.
#include <array>

#include <glm/glm.hpp>

#include "common/geometry.hpp"
#include "image/image.hpp"

namespace cumulus::env {

enum class Face { PosX, NegX, PosY, NegY, PosZ, NegZ };  // OpenEXR's order, top to bottom in the strip
inline constexpr int kFaceCount = 6;
const char* toString(Face face);  // "+X", ...

// A face seen from the cube's centre, in the environment frame: pixel (col, row) of the face
// (col to the right, row down, each 0..size-1) looks along
//   forward + right * s(col) - up * s(row),  s(i) = 2 i / (size - 1) - 1.
// Every face is right-handed (right = forward x up): an ordinary camera view, not a mirror image.
struct FaceFrame {
  glm::dvec3 forward, right, up;
};
FaceFrame faceFrame(Face face);

// Direction (not normalised) of pixel position (col, row) of a face of `size` pixels.
glm::dvec3 faceDirection(Face face, double col, double row, int size);

// The face a direction falls on, and its pixel position there (continuous, 0..size-1).
struct FacePosition {
  Face face;
  double col, row;
};
FacePosition facePosition(const glm::dvec3& direction, int size);

// Latitude-longitude map of width x height pixels: the direction of pixel position (x, y) and back.
glm::dvec3 latLongDirection(double x, double y, int width, int height);
glm::dvec2 latLongPosition(const glm::dvec3& direction, int width, int height);

// World direction of an environment direction, for a camera heading (degrees clockwise from north).
glm::dmat3 worldFromEnv(double heading_deg);

// Bilinear sample of a cube strip (width size, height 6 size, faces in Face order) at a direction.
glm::vec4 sampleCube(const image::FloatImage& strip, const glm::dvec3& direction);

// Cube face size a width x (width / 2) panorama is resampled from: at the centre of a face the
// cube's pixels are then no coarser than the panorama's at the equator (elsewhere they are finer,
// up to 3x at the cube's corners, which the resampling's 4 taps per pixel average).
int panoramaFaceSize(int width);

// The panorama, resampled from a cube strip: each pixel averages 4 bilinear taps placed on a
// 2 x 2 grid inside the pixel (a box filter over its footprint, so the cube's finer corners do not
// alias). Deterministic: the same strip gives the same bytes, whatever the thread count.
image::FloatImage resampleLatLong(const image::FloatImage& strip, int width, int height);

}  // namespace cumulus::env
