#pragma once
// In-memory float image shared by the renderer, the encoders and the comparison metrics.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/result.hpp"

namespace cumulus::image {

// Linear RGBA, row-major, row 0 = TOP of the picture (the order of EXR scanlines and PNG rows,
// so neither encoder has to flip), 4 floats per pixel.
struct FloatImage {
  int width = 0, height = 0;
  std::vector<float> rgba;

  FloatImage() = default;
  FloatImage(int w, int h);  // zero-filled

  float* pixel(int x, int y);
  const float* pixel(int x, int y) const;

  size_t pixelCount() const { return size_t(width) * size_t(height); }
  bool empty() const { return width <= 0 || height <= 0; }
  // Sets every pixel to the same value (tests and clear colours).
  void fill(float r, float g, float b, float a);
};

// The fields are public, so a caller can build an image whose buffer disagrees with its size;
// every encoder checks this first rather than reading out of bounds.
Status validate(const FloatImage& image);

// Largest image any decoder will allocate. A corrupt or hostile header can claim any size, and
// this turns that into an error instead of a multi-gigabyte allocation. 2^27 pixels is 2 GiB of
// floats, above any render this project makes (16k x 8k panoramas are 2^27).
inline constexpr int64_t kMaxDecodedPixels = int64_t(1) << 27;

// Ordered, so every encoder writes metadata in the same order -> deterministic output.
using Attributes = std::map<std::string, std::string>;

}  // namespace cumulus::image
