#include "vk/pipeline.hpp"

#include "embedded_shaders.h"

namespace cumulus::vk {
namespace {

Result<UniqueShaderModule> loadModule(Context& ctx, std::string_view name) {
  const auto words = shaders::find(name);
  if (words.empty()) return makeError(ErrorKind::NotFound, "shader '" + std::string(name) + "' is not embedded");
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = words.size() * sizeof(uint32_t);
  ci.pCode = words.data();
  VkShaderModule m;
  VK_TRY(vkCreateShaderModule(ctx.device(), &ci, nullptr, &m), "vkCreateShaderModule");
  return UniqueShaderModule(ctx.device(), m);
}

}  // namespace

Status Program::makeLayout(Context& ctx, std::span<const BindingDecl> bindings, uint32_t pushConstantBytes) {
  bindings_.assign(bindings.begin(), bindings.end());
  std::vector<VkDescriptorSetLayoutBinding> lb;
  for (const auto& b : bindings) {
    // Input attachments exist only in fragment shaders.
    const VkShaderStageFlags st =
        b.type == VK_DESCRIPTOR_TYPE_INPUT_ATTACHMENT ? VkShaderStageFlags(VK_SHADER_STAGE_FRAGMENT_BIT) : stages_;
    lb.push_back({b.binding, b.type, 1, st, nullptr});
  }
  VkDescriptorSetLayoutCreateInfo sci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  sci.bindingCount = uint32_t(lb.size());
  sci.pBindings = lb.data();
  VkDescriptorSetLayout sl;
  VK_TRY(vkCreateDescriptorSetLayout(ctx.device(), &sci, nullptr, &sl), "vkCreateDescriptorSetLayout");
  setLayout_ = UniqueDescriptorSetLayout(ctx.device(), sl);
  VkPushConstantRange range{stages_, 0, pushConstantBytes};
  VkPipelineLayoutCreateInfo lci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  lci.setLayoutCount = 1;
  lci.pSetLayouts = &sl;
  lci.pushConstantRangeCount = pushConstantBytes ? 1 : 0;
  lci.pPushConstantRanges = &range;
  VkPipelineLayout pl;
  VK_TRY(vkCreatePipelineLayout(ctx.device(), &lci, nullptr, &pl), "vkCreatePipelineLayout");
  layout_ = UniquePipelineLayout(ctx.device(), pl);
  return {};
}

Result<Program> Program::compute(Context& ctx, std::string_view shader, std::span<const BindingDecl> bindings,
                                 uint32_t pushConstantBytes) {
  Program p;
  p.bindPoint_ = VK_PIPELINE_BIND_POINT_COMPUTE;
  p.stages_ = VK_SHADER_STAGE_COMPUTE_BIT;
  CUMULUS_TRY(p.makeLayout(ctx, bindings, pushConstantBytes));
  CUMULUS_ASSIGN(UniqueShaderModule module, loadModule(ctx, shader));
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT,
              module.get(), "main", nullptr};
  ci.layout = p.layout_.get();
  VkPipeline pipe;
  VK_TRY(vkCreateComputePipelines(ctx.device(), VK_NULL_HANDLE, 1, &ci, nullptr, &pipe),
         ("vkCreateComputePipelines(" + std::string(shader) + ")").c_str());
  p.pipeline_ = UniquePipeline(ctx.device(), pipe);
  return p;
}

Result<Program> Program::graphics(Context& ctx, std::string_view vertexShader, std::string_view fragmentShader,
                                  std::span<const BindingDecl> bindings, uint32_t pushConstantBytes, VkFormat colorFormat,
                                  const GraphicsState& state) {
  Program p;
  p.bindPoint_ = VK_PIPELINE_BIND_POINT_GRAPHICS;
  p.stages_ = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT;
  CUMULUS_TRY(p.makeLayout(ctx, bindings, pushConstantBytes));
  CUMULUS_ASSIGN(UniqueShaderModule vs, loadModule(ctx, vertexShader));
  CUMULUS_ASSIGN(UniqueShaderModule fs, loadModule(ctx, fragmentShader));
  VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, vs.get(), "main", nullptr},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT, fs.get(), "main", nullptr}};
  VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  vp.viewportCount = 1;
  vp.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL;
  rs.cullMode = state.cullMode;
  rs.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  rs.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineColorBlendAttachmentState att{};
  if (state.premultipliedBlend && !state.renderPass) {
    att.blendEnable = VK_TRUE;
    att.srcColorBlendFactor = VK_BLEND_FACTOR_ONE;
    att.dstColorBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    att.colorBlendOp = VK_BLEND_OP_ADD;
    att.srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    att.dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    att.alphaBlendOp = VK_BLEND_OP_ADD;
  }
  att.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
  const std::vector<VkPipelineColorBlendAttachmentState> atts(state.renderPass ? state.colorAttachmentCount : 1, att);
  VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  if (state.renderPass) cb.flags = VK_PIPELINE_COLOR_BLEND_STATE_CREATE_RASTERIZATION_ORDER_ATTACHMENT_ACCESS_BIT_EXT;
  cb.attachmentCount = uint32_t(atts.size());
  cb.pAttachments = atts.data();
  VkDynamicState dyn[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
  VkPipelineDynamicStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  ds.dynamicStateCount = 2;
  ds.pDynamicStates = dyn;
  VkPipelineRenderingCreateInfo rci{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  rci.colorAttachmentCount = 1;
  rci.pColorAttachmentFormats = &colorFormat;
  VkGraphicsPipelineCreateInfo gci{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  if (state.renderPass) {
    gci.renderPass = state.renderPass;
    gci.subpass = 0;
  } else {
    gci.pNext = &rci;
  }
  gci.stageCount = 2;
  gci.pStages = stages;
  gci.pVertexInputState = &vi;
  gci.pInputAssemblyState = &ia;
  gci.pViewportState = &vp;
  gci.pRasterizationState = &rs;
  gci.pMultisampleState = &ms;
  gci.pColorBlendState = &cb;
  gci.pDynamicState = &ds;
  gci.layout = p.layout_.get();
  VkPipeline pipe;
  VK_TRY(vkCreateGraphicsPipelines(ctx.device(), VK_NULL_HANDLE, 1, &gci, nullptr, &pipe),
         ("vkCreateGraphicsPipelines(" + std::string(fragmentShader) + ")").c_str());
  p.pipeline_ = UniquePipeline(ctx.device(), pipe);
  return p;
}

Result<DescriptorArena> DescriptorArena::create(Context& ctx, uint32_t maxSets) {
  DescriptorArena a;
  VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, maxSets * 8},
                                  {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, maxSets * 4},
                                  {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, maxSets * 8},
                                  {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, maxSets * 8},
                                  {VK_DESCRIPTOR_TYPE_INPUT_ATTACHMENT, maxSets * 4}};
  VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  ci.maxSets = maxSets;
  ci.poolSizeCount = uint32_t(std::size(sizes));
  ci.pPoolSizes = sizes;
  VkDescriptorPool pool;
  VK_TRY(vkCreateDescriptorPool(ctx.device(), &ci, nullptr, &pool), "vkCreateDescriptorPool");
  a.pool_ = UniqueDescriptorPool(ctx.device(), pool);
  return a;
}

Result<VkDescriptorSet> DescriptorArena::set(Context& ctx, const Program& program, std::span<const Bind> binds) {
  VkDescriptorSetLayout sl = program.setLayout();
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pool_.get();
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &sl;
  VkDescriptorSet set;
  VK_TRY(vkAllocateDescriptorSets(ctx.device(), &ai, &set), "vkAllocateDescriptorSets");
  const auto& decls = program.bindings();
  if (binds.size() != decls.size())
    return makeError(ErrorKind::Internal, "descriptor set given " + std::to_string(binds.size()) + " bindings, layout has " +
                                              std::to_string(decls.size()));
  std::vector<VkWriteDescriptorSet> writes;
  std::vector<VkDescriptorImageInfo> images(binds.size());
  std::vector<VkDescriptorBufferInfo> buffers(binds.size());
  for (size_t i = 0; i < binds.size(); ++i) {
    const Bind& b = binds[i];
    const BindingDecl* decl = nullptr;
    for (const auto& d : decls)
      if (d.binding == b.binding) decl = &d;
    if (!decl) return makeError(ErrorKind::Internal, "binding " + std::to_string(b.binding) + " is not in the layout");
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = b.binding;
    w.descriptorCount = 1;
    w.descriptorType = decl->type;
    if (decl->type == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE || decl->type == VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER ||
        decl->type == VK_DESCRIPTOR_TYPE_INPUT_ATTACHMENT) {
      if (!b.image) return makeError(ErrorKind::Internal, "binding " + std::to_string(b.binding) + " needs an image");
      const bool sampled = decl->type == VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
      if (sampled && !b.sampler) return makeError(ErrorKind::Internal, "binding " + std::to_string(b.binding) + " needs a sampler");
      images[i] = {sampled ? b.sampler : VK_NULL_HANDLE, b.image->view(), VK_IMAGE_LAYOUT_GENERAL};
      w.pImageInfo = &images[i];
    } else {
      if (!b.buffer) return makeError(ErrorKind::Internal, "binding " + std::to_string(b.binding) + " needs a buffer");
      buffers[i] = {b.buffer->get(), 0, VK_WHOLE_SIZE};
      w.pBufferInfo = &buffers[i];
    }
    writes.push_back(w);
  }
  vkUpdateDescriptorSets(ctx.device(), uint32_t(writes.size()), writes.data(), 0, nullptr);
  return set;
}

Result<UniqueSampler> createLinearSampler(Context& ctx, VkSamplerAddressMode u, VkSamplerAddressMode v,
                                          VkSamplerAddressMode w) {
  VkSamplerCreateInfo ci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  ci.magFilter = VK_FILTER_LINEAR;
  ci.minFilter = VK_FILTER_LINEAR;
  ci.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
  ci.addressModeU = u;
  ci.addressModeV = v;
  ci.addressModeW = w;
  ci.maxLod = 0.0f;
  VkSampler sampler;
  VK_TRY(vkCreateSampler(ctx.device(), &ci, nullptr, &sampler), "vkCreateSampler");
  return UniqueSampler(ctx.device(), sampler);
}

Result<FeedbackRenderPass> FeedbackRenderPass::create(Context& ctx, VkFormat format, uint32_t attachmentCount) {
  if (!ctx.rasterOrderColorAccess())
    return makeError(ErrorKind::Unsupported, "the device lacks rasterizationOrderColorAttachmentAccess "
                                             "(VK_EXT_rasterization_order_attachment_access)");
  std::vector<VkAttachmentDescription2> atts(attachmentCount, {VK_STRUCTURE_TYPE_ATTACHMENT_DESCRIPTION_2});
  std::vector<VkAttachmentReference2> refs(attachmentCount, {VK_STRUCTURE_TYPE_ATTACHMENT_REFERENCE_2});
  for (uint32_t i = 0; i < attachmentCount; ++i) {
    atts[i].format = format;
    atts[i].samples = VK_SAMPLE_COUNT_1_BIT;
    atts[i].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    atts[i].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    atts[i].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    atts[i].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    // GENERAL throughout: a feedback loop (attachment and input at once) needs it, and the
    // images are read by compute passes afterwards in the same layout.
    atts[i].initialLayout = VK_IMAGE_LAYOUT_GENERAL;
    atts[i].finalLayout = VK_IMAGE_LAYOUT_GENERAL;
    refs[i].attachment = i;
    refs[i].layout = VK_IMAGE_LAYOUT_GENERAL;
    refs[i].aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
  }
  VkSubpassDescription2 sub{VK_STRUCTURE_TYPE_SUBPASS_DESCRIPTION_2};
  sub.flags = VK_SUBPASS_DESCRIPTION_RASTERIZATION_ORDER_ATTACHMENT_COLOR_ACCESS_BIT_EXT;
  sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  sub.colorAttachmentCount = attachmentCount;
  sub.pColorAttachments = refs.data();
  sub.inputAttachmentCount = attachmentCount;
  sub.pInputAttachments = refs.data();
  VkRenderPassCreateInfo2 ci{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO_2};
  ci.attachmentCount = attachmentCount;
  ci.pAttachments = atts.data();
  ci.subpassCount = 1;
  ci.pSubpasses = &sub;
  VkRenderPass pass;
  VK_TRY(vkCreateRenderPass2(ctx.device(), &ci, nullptr, &pass), "vkCreateRenderPass2");
  FeedbackRenderPass r;
  r.pass_ = UniqueRenderPass(ctx.device(), pass);
  r.count_ = attachmentCount;
  return r;
}

Result<UniqueFramebuffer> FeedbackRenderPass::framebuffer(Context& ctx, std::span<const Image* const> images) const {
  if (images.size() != count_) return makeError(ErrorKind::Internal, "framebuffer given the wrong number of images");
  std::vector<VkImageView> views;
  for (const Image* i : images) views.push_back(i->view());
  VkFramebufferCreateInfo ci{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  ci.renderPass = pass_.get();
  ci.attachmentCount = count_;
  ci.pAttachments = views.data();
  ci.width = images[0]->extent().width;
  ci.height = images[0]->extent().height;
  ci.layers = 1;
  VkFramebuffer fb;
  VK_TRY(vkCreateFramebuffer(ctx.device(), &ci, nullptr, &fb), "vkCreateFramebuffer");
  return UniqueFramebuffer(ctx.device(), fb);
}

void FeedbackRenderPass::begin(VkCommandBuffer cmd, VkFramebuffer fb, Extent3 size,
                               std::span<const VkClearColorValue> clear) const {
  std::vector<VkClearValue> values(count_);
  for (uint32_t i = 0; i < count_ && i < clear.size(); ++i) values[i].color = clear[i];
  VkRenderPassBeginInfo bi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  bi.renderPass = pass_.get();
  bi.framebuffer = fb;
  bi.renderArea = {{0, 0}, {size.width, size.height}};
  bi.clearValueCount = count_;
  bi.pClearValues = values.data();
  vkCmdBeginRenderPass(cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
  VkViewport vp{0.0f, 0.0f, float(size.width), float(size.height), 0.0f, 1.0f};
  VkRect2D sc{{0, 0}, {size.width, size.height}};
  vkCmdSetViewport(cmd, 0, 1, &vp);
  vkCmdSetScissor(cmd, 0, 1, &sc);
}

void beginColorRendering(VkCommandBuffer cmd, const Image& target, VkAttachmentLoadOp load) {
  const Extent3 e = target.extent();
  VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  color.imageView = target.view();
  color.imageLayout = VK_IMAGE_LAYOUT_GENERAL;
  color.loadOp = load;  // the clear value is zero
  color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
  ri.renderArea = {{0, 0}, {e.width, e.height}};
  ri.layerCount = 1;
  ri.colorAttachmentCount = 1;
  ri.pColorAttachments = &color;
  vkCmdBeginRendering(cmd, &ri);
  VkViewport vp{0.0f, 0.0f, float(e.width), float(e.height), 0.0f, 1.0f};
  VkRect2D sc{{0, 0}, {e.width, e.height}};
  vkCmdSetViewport(cmd, 0, 1, &vp);
  vkCmdSetScissor(cmd, 0, 1, &sc);
}

void dispatch(VkCommandBuffer cmd, const Program& program, VkDescriptorSet set, const void* push, uint32_t pushBytes,
              Extent3 threads, Extent3 localSize) {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, program.pipeline());
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, program.layout(), 0, 1, &set, 0, nullptr);
  if (push && pushBytes) vkCmdPushConstants(cmd, program.layout(), program.stages(), 0, pushBytes, push);
  auto groups = [](uint32_t n, uint32_t l) { return (n + l - 1) / l; };
  vkCmdDispatch(cmd, groups(threads.width, localSize.width), groups(threads.height, localSize.height),
                groups(threads.depth, localSize.depth));
}

}  // namespace cumulus::vk
