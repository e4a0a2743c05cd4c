#pragma once
// Buffers and images, each owning its memory. Every image lives in VK_IMAGE_LAYOUT_GENERAL
// from creation on (only upload() and readback() move it to a transfer layout and back):
// Cumulus reads and writes its images as storage images and colour attachments in a strict
// pass order, so layout transitions between passes would buy nothing; passes are separated by
// memory barriers (see barrier()).
#include <cstdint>
#include <span>
#include <vector>

#include "vk/context.hpp"

namespace cumulus::vk {

class Buffer {
 public:
  enum class Memory { DeviceLocal, HostVisible };
  static Result<Buffer> create(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, Memory memory);
  Buffer() = default;
  Buffer(Buffer&&) noexcept = default;
  Buffer& operator=(Buffer&&) noexcept = default;
  ~Buffer();

  VkBuffer get() const { return buffer_.get(); }
  VkDeviceSize size() const { return size_; }
  void* mapped() const { return mapped_; }  // non-null for HostVisible (host-coherent) buffers

  // Copies `bytes` into the buffer (through a staging buffer when it is device-local).
  Status upload(Context& ctx, const void* data, VkDeviceSize size, VkDeviceSize offset = 0);
  // The whole buffer's contents, after all submitted work (through a staging buffer when device-local).
  Result<std::vector<uint8_t>> readback(Context& ctx) const;

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  UniqueBuffer buffer_;
  UniqueMemory memory_;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;
};

struct Extent3 {
  uint32_t width = 1, height = 1, depth = 1;
  uint64_t texels() const { return uint64_t(width) * height * depth; }
};

class Image {
 public:
  // A 2D image when extent.depth == 1 and `volume` is false, else a 3D image.
  static Result<Image> create(Context& ctx, Extent3 extent, VkFormat format, VkImageUsageFlags usage, bool volume = false);
  Image() = default;
  Image(Image&&) noexcept = default;
  Image& operator=(Image&&) noexcept = default;

  VkImage get() const { return image_.get(); }
  VkImageView view() const { return view_.get(); }
  VkFormat format() const { return format_; }
  Extent3 extent() const { return extent_; }
  bool isVolume() const { return volume_; }
  uint32_t bytesPerTexel() const;

  // Whole-image transfers of tightly packed texels (x fastest, then y, then z).
  Status upload(Context& ctx, const void* data, size_t size);
  Result<std::vector<uint8_t>> readback(Context& ctx) const;
  // Records a copy of the whole image into `buffer` (made with TRANSFER_DST usage, large enough),
  // visible to the host once the submission completes; after everything recorded before it.
  void recordCopyTo(VkCommandBuffer cmd, const Buffer& buffer) const;

 private:
  UniqueImage image_;
  UniqueMemory memory_;
  UniqueImageView view_;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  Extent3 extent_;
  bool volume_ = false;
};

// A global memory barrier between two passes (synchronization2).
void barrier(VkCommandBuffer cmd, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
             VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess);

// The common case: everything written by shaders/transfers before is visible to everything after.
void fullBarrier(VkCommandBuffer cmd);

}  // namespace cumulus::vk
