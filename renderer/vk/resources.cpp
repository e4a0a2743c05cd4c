#include "vk/resources.hpp"

#include <cstring>

namespace cumulus::vk {
namespace {

Result<UniqueMemory> allocate(Context& ctx, const VkMemoryRequirements& req, VkMemoryPropertyFlags props) {
  CUMULUS_ASSIGN(uint32_t type, ctx.findMemoryType(req.memoryTypeBits, props));
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  VkDeviceMemory mem;
  VK_TRY(vkAllocateMemory(ctx.device(), &ai, nullptr, &mem), "vkAllocateMemory");
  return UniqueMemory(ctx.device(), mem);
}

}  // namespace

void barrier(VkCommandBuffer cmd, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
             VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess) {
  VkMemoryBarrier2 mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
  mb.srcStageMask = srcStage;
  mb.srcAccessMask = srcAccess;
  mb.dstStageMask = dstStage;
  mb.dstAccessMask = dstAccess;
  VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  di.memoryBarrierCount = 1;
  di.pMemoryBarriers = &mb;
  vkCmdPipelineBarrier2(cmd, &di);
}

namespace {
// Moves a whole GENERAL image to `layout` for a transfer and back afterwards (transfers are
// faster, and validation quiet, in the transfer-optimal layouts).
void transition(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to) {
  VkImageMemoryBarrier2 ib{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  ib.srcStageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  ib.srcAccessMask = VK_ACCESS_2_MEMORY_WRITE_BIT;
  ib.dstStageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  ib.dstAccessMask = VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT;
  ib.oldLayout = from;
  ib.newLayout = to;
  ib.srcQueueFamilyIndex = ib.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  ib.image = image;
  ib.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  di.imageMemoryBarrierCount = 1;
  di.pImageMemoryBarriers = &ib;
  vkCmdPipelineBarrier2(cmd, &di);
}
}  // namespace

void fullBarrier(VkCommandBuffer cmd) {
  barrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT,
          VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
}

Result<Buffer> Buffer::create(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, Memory memory) {
  Buffer b;
  b.device_ = ctx.device();
  b.size_ = size;
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size;
  bci.usage = usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer handle;
  VK_TRY(vkCreateBuffer(ctx.device(), &bci, nullptr, &handle), "vkCreateBuffer");
  b.buffer_ = UniqueBuffer(ctx.device(), handle);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device(), handle, &req);
  const VkMemoryPropertyFlags props = memory == Memory::HostVisible
                                          ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
                                          : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  CUMULUS_ASSIGN(b.memory_, allocate(ctx, req, props));
  VK_TRY(vkBindBufferMemory(ctx.device(), handle, b.memory_.get(), 0), "vkBindBufferMemory");
  if (memory == Memory::HostVisible)
    VK_TRY(vkMapMemory(ctx.device(), b.memory_.get(), 0, VK_WHOLE_SIZE, 0, &b.mapped_), "vkMapMemory");
  return b;
}

Buffer::~Buffer() {
  if (mapped_ && memory_) vkUnmapMemory(device_, memory_.get());
}

Status Buffer::upload(Context& ctx, const void* data, VkDeviceSize size, VkDeviceSize offset) {
  if (offset + size > size_) return makeError(ErrorKind::Internal, "buffer upload out of range");
  if (mapped_) {
    std::memcpy(static_cast<uint8_t*>(mapped_) + offset, data, size);
    return {};
  }
  CUMULUS_ASSIGN(Buffer staging, Buffer::create(ctx, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, Memory::HostVisible));
  std::memcpy(staging.mapped(), data, size);
  return ctx.submitAndWait([&](VkCommandBuffer cmd) {
    VkBufferCopy region{0, offset, size};
    vkCmdCopyBuffer(cmd, staging.get(), buffer_.get(), 1, &region);
    fullBarrier(cmd);
  });
}

Result<std::vector<uint8_t>> Buffer::readback(Context& ctx) const {
  const Buffer* source = this;
  Buffer staging;
  if (!mapped_) {
    CUMULUS_ASSIGN(staging, Buffer::create(ctx, size_, VK_BUFFER_USAGE_TRANSFER_DST_BIT, Memory::HostVisible));
    source = &staging;
  }
  // Even a host-visible buffer needs a host-read barrier after the device's writes.
  CUMULUS_TRY(ctx.submitAndWait([&](VkCommandBuffer cmd) {
    if (source != this) {
      fullBarrier(cmd);
      VkBufferCopy region{0, 0, size_};
      vkCmdCopyBuffer(cmd, buffer_.get(), staging.get(), 1, &region);
    }
    barrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
            VK_ACCESS_2_HOST_READ_BIT);
  }));
  const auto* p = static_cast<const uint8_t*>(source->mapped());
  return std::vector<uint8_t>(p, p + size_);
}

uint32_t Image::bytesPerTexel() const {
  switch (format_) {
    case VK_FORMAT_R32G32B32A32_SFLOAT: return 16;
    case VK_FORMAT_R16G16B16A16_SFLOAT: return 8;
    case VK_FORMAT_R32_SFLOAT: return 4;
    case VK_FORMAT_R8G8B8A8_UNORM: return 4;
    case VK_FORMAT_R16G16_UNORM: return 4;
    case VK_FORMAT_R16G16_SFLOAT: return 4;
    case VK_FORMAT_R8G8_UNORM: return 2;
    case VK_FORMAT_R16_SFLOAT: return 2;
    default: return 0;
  }
}

Result<Image> Image::create(Context& ctx, Extent3 extent, VkFormat format, VkImageUsageFlags usage, bool volume) {
  Image img;
  img.format_ = format;
  img.extent_ = extent;
  img.volume_ = volume || extent.depth > 1;
  if (img.bytesPerTexel() == 0) return makeError(ErrorKind::Internal, "image format not in Image::bytesPerTexel");
  VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  ici.imageType = img.volume_ ? VK_IMAGE_TYPE_3D : VK_IMAGE_TYPE_2D;
  ici.format = format;
  ici.extent = {extent.width, extent.height, extent.depth};
  ici.mipLevels = 1;
  ici.arrayLayers = 1;
  ici.samples = VK_SAMPLE_COUNT_1_BIT;
  ici.tiling = VK_IMAGE_TILING_OPTIMAL;
  ici.usage = usage | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  ici.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  VkImage handle;
  VK_TRY(vkCreateImage(ctx.device(), &ici, nullptr, &handle), "vkCreateImage");
  img.image_ = UniqueImage(ctx.device(), handle);
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(ctx.device(), handle, &req);
  CUMULUS_ASSIGN(img.memory_, allocate(ctx, req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT));
  VK_TRY(vkBindImageMemory(ctx.device(), handle, img.memory_.get(), 0), "vkBindImageMemory");
  VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  vci.image = handle;
  vci.viewType = img.volume_ ? VK_IMAGE_VIEW_TYPE_3D : VK_IMAGE_VIEW_TYPE_2D;
  vci.format = format;
  vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  VkImageView view;
  VK_TRY(vkCreateImageView(ctx.device(), &vci, nullptr, &view), "vkCreateImageView");
  img.view_ = UniqueImageView(ctx.device(), view);
  // Move to GENERAL once, for good, and clear so no pass ever reads undefined texels.
  CUMULUS_TRY(ctx.submitAndWait([&](VkCommandBuffer cmd) {
    transition(cmd, handle, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL);
    VkClearColorValue zero{};
    VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdClearColorImage(cmd, handle, VK_IMAGE_LAYOUT_GENERAL, &zero, 1, &range);
    fullBarrier(cmd);
  }));
  return img;
}

Status Image::upload(Context& ctx, const void* data, size_t size) {
  if (size != extent_.texels() * bytesPerTexel()) return makeError(ErrorKind::Internal, "image upload size mismatch");
  CUMULUS_ASSIGN(Buffer staging, Buffer::create(ctx, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, Buffer::Memory::HostVisible));
  std::memcpy(staging.mapped(), data, size);
  return ctx.submitAndWait([&](VkCommandBuffer cmd) {
    transition(cmd, image_.get(), VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {extent_.width, extent_.height, extent_.depth};
    vkCmdCopyBufferToImage(cmd, staging.get(), image_.get(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    transition(cmd, image_.get(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL);
  });
}

void Image::recordCopyTo(VkCommandBuffer cmd, const Buffer& buffer) const {
  barrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
          VK_ACCESS_2_TRANSFER_READ_BIT);
  transition(cmd, image_.get(), VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {extent_.width, extent_.height, extent_.depth};
  vkCmdCopyImageToBuffer(cmd, image_.get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buffer.get(), 1, &region);
  transition(cmd, image_.get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL);
  barrier(cmd, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
          VK_ACCESS_2_HOST_READ_BIT);
}

Result<std::vector<uint8_t>> Image::readback(Context& ctx) const {
  const size_t size = extent_.texels() * bytesPerTexel();
  CUMULUS_ASSIGN(Buffer staging, Buffer::create(ctx, size, VK_BUFFER_USAGE_TRANSFER_DST_BIT, Buffer::Memory::HostVisible));
  CUMULUS_TRY(ctx.submitAndWait([&](VkCommandBuffer cmd) { recordCopyTo(cmd, staging); }));
  const auto* p = static_cast<const uint8_t*>(staging.mapped());
  return std::vector<uint8_t>(p, p + size);
}

}  // namespace cumulus::vk
