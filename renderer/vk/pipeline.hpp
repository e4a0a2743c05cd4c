#pragma once
// Compute and graphics pipelines built from embedded SPIR-V, with descriptor set layouts made
// from the binding numbers declared in shaders/shared/ (one set per pipeline, set = 0).
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "vk/context.hpp"
#include "vk/resources.hpp"

namespace cumulus::vk {

struct BindingDecl {
  uint32_t binding;
  VkDescriptorType type;
};

// Fixed-function choices of a graphics pipeline.
struct GraphicsState {
  VkCullModeFlags cullMode = VK_CULL_MODE_NONE;
  // Premultiplied-alpha "over", drawn back to front: dst = src + (1 - src.a) dst (all channels).
  bool premultipliedBlend = false;
  // Subpass 0 of this render pass (a FeedbackRenderPass) instead of dynamic rendering; its
  // colour attachments are written without blending and read back in rasterization order.
  VkRenderPass renderPass = VK_NULL_HANDLE;
  uint32_t colorAttachmentCount = 1;
};

// A render pass of one subpass whose colour attachments (all of one format, GENERAL layout,
// cleared on load) are also its input attachments, read with
// VK_EXT_rasterization_order_attachment_access: each fragment sees what the fragments drawn
// before it at its pixel wrote, in primitive order, with no barriers. Needs
// Context::rasterOrderColorAccess().
class FeedbackRenderPass {
 public:
  static Result<FeedbackRenderPass> create(Context& ctx, VkFormat format, uint32_t attachmentCount);
  FeedbackRenderPass() = default;
  FeedbackRenderPass(FeedbackRenderPass&&) noexcept = default;
  FeedbackRenderPass& operator=(FeedbackRenderPass&&) noexcept = default;
  VkRenderPass get() const { return pass_.get(); }
  uint32_t attachmentCount() const { return count_; }

  // A framebuffer over `images` (attachmentCount() of them, same size, made with
  // COLOR_ATTACHMENT and INPUT_ATTACHMENT usage).
  Result<UniqueFramebuffer> framebuffer(Context& ctx, std::span<const Image* const> images) const;
  // Begins the pass, clearing attachment i to clear[i], with viewport and scissor set.
  void begin(VkCommandBuffer cmd, VkFramebuffer fb, Extent3 size, std::span<const VkClearColorValue> clear) const;

 private:
  UniqueRenderPass pass_;
  uint32_t count_ = 0;
};

class Program {
 public:
  // A compute pipeline from shaders/<shader> (for example "atmosphere/transmittance.comp").
  static Result<Program> compute(Context& ctx, std::string_view shader, std::span<const BindingDecl> bindings,
                                 uint32_t pushConstantBytes);
  // A graphics pipeline drawing non-indexed triangles with no vertex input (vertex pulling),
  // one colour attachment of `colorFormat`, no depth, no blending; rendered with dynamic rendering.
  static Result<Program> graphics(Context& ctx, std::string_view vertexShader, std::string_view fragmentShader,
                                  std::span<const BindingDecl> bindings, uint32_t pushConstantBytes, VkFormat colorFormat,
                                  const GraphicsState& state = {});

  Program() = default;
  Program(Program&&) noexcept = default;
  Program& operator=(Program&&) noexcept = default;

  VkPipeline pipeline() const { return pipeline_.get(); }
  VkPipelineLayout layout() const { return layout_.get(); }
  VkDescriptorSetLayout setLayout() const { return setLayout_.get(); }
  VkPipelineBindPoint bindPoint() const { return bindPoint_; }
  const std::vector<BindingDecl>& bindings() const { return bindings_; }
  VkShaderStageFlags stages() const { return stages_; }

 private:
  Status makeLayout(Context& ctx, std::span<const BindingDecl> bindings, uint32_t pushConstantBytes);

  UniqueDescriptorSetLayout setLayout_;
  UniquePipelineLayout layout_;
  UniquePipeline pipeline_;
  VkPipelineBindPoint bindPoint_ = VK_PIPELINE_BIND_POINT_COMPUTE;
  VkShaderStageFlags stages_ = 0;
  std::vector<BindingDecl> bindings_;
};

// What to bind at one binding slot.
struct Bind {
  uint32_t binding;
  const Image* image = nullptr;    // storage image, or sampled with `sampler` (GENERAL layout)
  const Buffer* buffer = nullptr;  // uniform or storage buffer (whole range)
  // (an INPUT_ATTACHMENT binding takes `image` too)
  VkSampler sampler = VK_NULL_HANDLE;
  static Bind storageImage(uint32_t b, const Image& i) { return {b, &i, nullptr, VK_NULL_HANDLE}; }
  static Bind buffer_(uint32_t b, const Buffer& buf) { return {b, nullptr, &buf, VK_NULL_HANDLE}; }
  static Bind sampled(uint32_t b, const Image& i, VkSampler s) { return {b, &i, nullptr, s}; }
};

// A linear-filtering sampler with per-axis address modes (u, v, w), no mipmaps.
Result<UniqueSampler> createLinearSampler(Context& ctx, VkSamplerAddressMode u, VkSamplerAddressMode v,
                                          VkSamplerAddressMode w);

// Descriptor sets for one frame or one precompute; all freed together when it is destroyed.
class DescriptorArena {
 public:
  static Result<DescriptorArena> create(Context& ctx, uint32_t maxSets = 64);
  DescriptorArena() = default;
  DescriptorArena(DescriptorArena&&) noexcept = default;
  DescriptorArena& operator=(DescriptorArena&&) noexcept = default;

  // Allocates a set for `program` and writes `binds`; every binding the program declares must be given.
  Result<VkDescriptorSet> set(Context& ctx, const Program& program, std::span<const Bind> binds);

 private:
  UniqueDescriptorPool pool_;
};

// Begins dynamic rendering into one colour attachment of `target` (GENERAL layout, cleared to
// zero or its contents kept as `load` says, always stored) with a viewport and scissor
// covering it. End with vkCmdEndRendering.
void beginColorRendering(VkCommandBuffer cmd, const Image& target, VkAttachmentLoadOp load);

// Binds `program` and its set, pushes `push` (if any) and dispatches enough groups to cover
// `threads` with the given local size.
void dispatch(VkCommandBuffer cmd, const Program& program, VkDescriptorSet set, const void* push, uint32_t pushBytes,
              Extent3 threads, Extent3 localSize);

}  // namespace cumulus::vk
