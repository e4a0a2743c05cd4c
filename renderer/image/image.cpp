#include "image/image.hpp"

#include <algorithm>
#include <cassert>

namespace cumulus::image {

FloatImage::FloatImage(int w, int h) : width(w), height(h) {
  assert(w >= 0 && h >= 0);
  rgba.assign(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * 4, 0.0f);
}

float* FloatImage::pixel(int x, int y) {
  assert(x >= 0 && x < width && y >= 0 && y < height);
  return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
}

const float* FloatImage::pixel(int x, int y) const {
  assert(x >= 0 && x < width && y >= 0 && y < height);
  return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
}

void FloatImage::fill(float r, float g, float b, float a) {
  for (size_t i = 0; i + 3 < rgba.size(); i += 4) {
    rgba[i + 0] = r;
    rgba[i + 1] = g;
    rgba[i + 2] = b;
    rgba[i + 3] = a;
  }
}

Status validate(const FloatImage& image) {
  if (image.width < 0 || image.height < 0)
    return makeError(ErrorKind::InvalidArgument, "image has negative size " + std::to_string(image.width) +
                                                     "x" + std::to_string(image.height));
  const size_t expected = image.pixelCount() * 4;
  if (image.rgba.size() != expected)
    return makeError(ErrorKind::InvalidArgument,
                     "image " + std::to_string(image.width) + "x" + std::to_string(image.height) + " has " +
                         std::to_string(image.rgba.size()) + " floats, expected " + std::to_string(expected));
  return {};
}

}  // namespace cumulus::image
