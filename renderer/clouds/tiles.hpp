#pragma once
// Screen-tile lists of particles for the compute path of volume-aware blending (devices
// without rasterization-order attachment access).
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "lut/cloud_lut_gpu.hpp"

namespace cumulus::clouds {

struct TileLists {
  int tilesX = 0, tilesY = 0;
  std::vector<uint32_t> offsets;    // tilesX * tilesY + 1: tile t's particles are [offsets[t], offsets[t + 1])
  std::vector<uint32_t> particles;  // indices into the particle array
};

// Bins `particles` (back to front) into tiles of `tileSize` pixels over an image of `size`
// pixels, by the exact screen rectangle of each particle's ellipsoid under clipFromView (Vulkan
// clip space; the flat-base cut only shrinks it). An ellipsoid reaching the camera plane covers
// every tile, one wholly behind it or off screen none. Within a tile the particles keep their
// order.
TileLists binParticles(const std::vector<lut::gpu::CloudParticle>& particles, const glm::mat4& clipFromView,
                       glm::ivec2 size, int tileSize);

}  // namespace cumulus::clouds
