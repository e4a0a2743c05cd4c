// Vulkan core: device selection, resources, pipelines, submission, timestamps, validation.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "gpu_fixture.hpp"
#include "shared/test_bindings.h"
#include "vk/pipeline.hpp"
#include "vk/resources.hpp"
#include "vk/timer.hpp"

namespace cumulus {
namespace {

using test::gpu;
using test::GpuTest;

TEST_F(GpuTest, ChosenDeviceMeetsEveryRequirement) {
  const auto& chosen = gpu().chosenDevice();
  EXPECT_TRUE(chosen.chosen);
  EXPECT_TRUE(chosen.rejections.empty());
  EXPECT_FALSE(chosen.name.empty());
  EXPECT_TRUE(gpu().validationEnabled());
}

TEST(DeviceSelection, UnknownNameFailsAndSaysWhyEachDeviceWasRejected) {
  vk::ContextOptions o = test::validatedOptions();
  o.deviceSelector = "no-such-gpu-xyz";
  auto ctx = vk::Context::create(o);
  ASSERT_FALSE(ctx.ok());
  EXPECT_EQ(ctx.error().kind, ErrorKind::Unsupported);
  EXPECT_NE(ctx.error().message.find("no-such-gpu-xyz"), std::string::npos) << ctx.error().message;
  EXPECT_NE(ctx.error().message.find("not selected by device selector"), std::string::npos) << ctx.error().message;
}

TEST(DeviceSelection, SelectByIndexAndByName) {
  vk::ContextOptions o = test::validatedOptions();
  o.deviceSelector = std::to_string(gpu().chosenDevice().index);
  auto byIndex = vk::Context::create(o);
  ASSERT_TRUE(byIndex.ok()) << byIndex.error().message;
  EXPECT_EQ((*byIndex)->chosenDevice().name, gpu().chosenDevice().name);
  // A case-insensitive substring of the name selects the same device.
  std::string part = gpu().chosenDevice().name.substr(0, 4);
  for (char& c : part) c = char(std::toupper(static_cast<unsigned char>(c)));
  o.deviceSelector = part;
  auto byName = vk::Context::create(o);
  ASSERT_TRUE(byName.ok()) << byName.error().message;
  EXPECT_EQ((*byName)->chosenDevice().name, gpu().chosenDevice().name);
  test::expectNoValidationMessages(**byIndex);
  test::expectNoValidationMessages(**byName);
}

TEST_F(GpuTest, ValidationMessagesAreCounted) {
  // A zero-sized buffer is invalid usage (VUID-VkBufferCreateInfo-size-00912); the layer must
  // report it, which proves the messenger that every other test relies on works.
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = 0;
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer b = VK_NULL_HANDLE;
  VkResult r = vkCreateBuffer(gpu().device(), &bci, nullptr, &b);
  if (r == VK_SUCCESS && b) vkDestroyBuffer(gpu().device(), b, nullptr);
  EXPECT_GE(gpu().validationLog().errors(), 1u);
  gpu().validationLog().clear();
}

TEST_F(GpuTest, Image2DUploadDispatchReadbackIsExact) {
  auto& ctx = gpu();
  const uint32_t w = 37, h = 23;  // not multiples of the 8x8 workgroup: exercises the edge guard
  auto img = vk::Image::create(ctx, {w, h, 1}, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT);
  ASSERT_TRUE(img.ok()) << img.error().message;
  std::vector<float> initial(size_t(w) * h * 4);
  for (size_t i = 0; i < initial.size(); ++i) initial[i] = float(i % 97) * 0.25f;
  ASSERT_TRUE(img->upload(ctx, initial.data(), initial.size() * sizeof(float)).ok());

  std::vector<float> data(1 + size_t(w) * h);
  data[0] = 3.0f;  // scale
  for (size_t i = 1; i < data.size(); ++i) data[i] = float(i - 1) * 0.5f;
  auto buf = vk::Buffer::create(ctx, data.size() * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                vk::Buffer::Memory::DeviceLocal);
  ASSERT_TRUE(buf.ok());
  ASSERT_TRUE(buf->upload(ctx, data.data(), data.size() * sizeof(float)).ok());

  const vk::BindingDecl decls[] = {{TEST_BINDING_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                                   {TEST_BINDING_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
  auto prog = vk::Program::compute(ctx, "test/fill.comp", decls, 0);
  ASSERT_TRUE(prog.ok()) << prog.error().message;
  auto arena = vk::DescriptorArena::create(ctx, 1);
  ASSERT_TRUE(arena.ok());
  const vk::Bind binds[] = {vk::Bind::storageImage(TEST_BINDING_IMAGE, *img), vk::Bind::buffer_(TEST_BINDING_BUFFER, *buf)};
  auto set = arena->set(ctx, *prog, binds);
  ASSERT_TRUE(set.ok()) << set.error().message;
  ASSERT_TRUE(ctx.submitAndWait([&](VkCommandBuffer cmd) {
                   vk::dispatch(cmd, *prog, *set, nullptr, 0, {w, h, 1}, {8, 8, 1});
                   vk::fullBarrier(cmd);
                 }).ok());
  auto bytes = img->readback(ctx);
  ASSERT_TRUE(bytes.ok());
  std::vector<float> out(bytes->size() / sizeof(float));
  std::memcpy(out.data(), bytes->data(), bytes->size());
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const size_t i = (size_t(y) * w + x) * 4;
      ASSERT_EQ(out[i + 0], initial[i + 0] + float(x)) << x << "," << y;
      ASSERT_EQ(out[i + 1], initial[i + 1] + float(y));
      ASSERT_EQ(out[i + 2], initial[i + 2] + 3.0f * data[1 + y * w + x]);
      ASSERT_EQ(out[i + 3], initial[i + 3] + 1.0f);
    }
}

TEST_F(GpuTest, BufferRoundTripsThroughTheDevice) {
  for (auto memory : {vk::Buffer::Memory::DeviceLocal, vk::Buffer::Memory::HostVisible}) {
    auto buf = vk::Buffer::create(gpu(), 1000, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, memory);
    ASSERT_TRUE(buf.ok());
    std::vector<uint8_t> bytes(1000);
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = uint8_t(i * 7 + 3);
    ASSERT_TRUE(buf->upload(gpu(), bytes.data(), 600).ok());
    ASSERT_TRUE(buf->upload(gpu(), bytes.data() + 600, 400, 600).ok());
    auto back = buf->readback(gpu());
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, bytes);
    EXPECT_FALSE(buf->upload(gpu(), bytes.data(), 1000, 1).ok()) << "an upload past the end must be refused";
  }
}

TEST_F(GpuTest, Image3DRoundTripIsExact) {
  auto& ctx = gpu();
  auto img = vk::Image::create(ctx, {5, 4, 3}, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT, true);
  ASSERT_TRUE(img.ok());
  EXPECT_TRUE(img->isVolume());
  std::vector<float> v(5 * 4 * 3 * 4);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i) * 1.5f - 7.0f;
  ASSERT_TRUE(img->upload(ctx, v.data(), v.size() * sizeof(float)).ok());
  auto bytes = img->readback(ctx);
  ASSERT_TRUE(bytes.ok());
  ASSERT_EQ(bytes->size(), v.size() * sizeof(float));
  EXPECT_EQ(std::memcmp(bytes->data(), v.data(), bytes->size()), 0);
  EXPECT_FALSE(img->upload(ctx, v.data(), 12).ok()) << "a wrong-sized upload must be refused";
}

TEST_F(GpuTest, NewImagesAreCleared) {
  auto img = vk::Image::create(gpu(), {8, 8, 1}, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT);
  ASSERT_TRUE(img.ok());
  auto bytes = img->readback(gpu());
  ASSERT_TRUE(bytes.ok());
  for (uint8_t b : *bytes) ASSERT_EQ(b, 0);
}

TEST_F(GpuTest, MissingShaderIsAnError) {
  auto prog = vk::Program::compute(gpu(), "no/such.comp", {}, 0);
  ASSERT_FALSE(prog.ok());
  EXPECT_EQ(prog.error().kind, ErrorKind::NotFound);
}

// Both ways of timing passes: timestamps in the frame's command buffer, and one host-timed
// submission per pass (which must run the passes in order, each seeing the previous one's writes).
class PassTimingTest : public GpuTest, public ::testing::WithParamInterface<vk::PassTiming> {};

TEST_P(PassTimingTest, ReportsEachPass) {
  auto& ctx = gpu();
  auto timer = vk::GpuTimer::create(ctx, 4, GetParam());
  ASSERT_TRUE(timer.ok());
  EXPECT_EQ(timer->timing(), GetParam());
  auto buf = vk::Buffer::create(ctx, 64 * 64 * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::DeviceLocal);
  ASSERT_TRUE(buf.ok());
  const vk::BindingDecl decls[] = {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
  auto prog = vk::Program::compute(ctx, "test/spin.comp", decls, sizeof(uint32_t));
  ASSERT_TRUE(prog.ok());
  auto arena = vk::DescriptorArena::create(ctx, 1);
  ASSERT_TRUE(arena.ok());
  const vk::Bind binds[] = {vk::Bind::buffer_(0, *buf)};
  auto set = arena->set(ctx, *prog, binds);
  ASSERT_TRUE(set.ok());
  const uint32_t small = 10, large = 20000;
  ASSERT_TRUE(ctx.submitAndWait([&](VkCommandBuffer cmd) {
                   timer->reset(cmd);
                   timer->pass(cmd, "small", [&](VkCommandBuffer c) {
                     vk::dispatch(c, *prog, *set, &small, sizeof small, {4096, 1, 1}, {64, 1, 1});
                   });
                   vk::fullBarrier(cmd);
                   timer->pass(cmd, "large", [&](VkCommandBuffer c) {
                     vk::dispatch(c, *prog, *set, &large, sizeof large, {4096, 1, 1}, {64, 1, 1});
                   });
                   vk::fullBarrier(cmd);
                 }).ok());
  auto times = timer->results(ctx);
  ASSERT_TRUE(times.ok());
  ASSERT_EQ(times->size(), 2u);
  EXPECT_EQ((*times)[0].name, "small");
  EXPECT_EQ((*times)[1].name, "large");
  EXPECT_GE((*times)[0].ms, 0.0);
  // 2000x the work: the device time must show it (a ratio in one run, not an absolute figure).
  EXPECT_GT((*times)[1].ms, (*times)[0].ms);
}

INSTANTIATE_TEST_SUITE_P(Timing, PassTimingTest, ::testing::Values(vk::PassTiming::Timestamps, vk::PassTiming::Serial),
                         [](const auto& p) { return std::string(vk::toString(p.param)); });

TEST(PassTiming, NamesParse) {
  auto serial = vk::parsePassTiming("serial"), timestamps = vk::parsePassTiming("timestamps");
  ASSERT_TRUE(serial.ok() && timestamps.ok());
  EXPECT_EQ(*serial, vk::PassTiming::Serial);
  EXPECT_EQ(*timestamps, vk::PassTiming::Timestamps);
  auto bad = vk::parsePassTiming("wall");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("timestamps, serial"), std::string::npos);
}

TEST(Submission, TimeoutBecomesDeviceLostNotAHang) {
  vk::ContextOptions o = test::validatedOptions();
  o.submitTimeout = std::chrono::milliseconds(1);
  auto ctx = vk::Context::create(o);
  ASSERT_TRUE(ctx.ok());
  auto& c = **ctx;
  auto buf = vk::Buffer::create(c, 64 * 256 * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::Buffer::Memory::HostVisible);
  ASSERT_TRUE(buf.ok());
  const vk::BindingDecl decls[] = {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
  auto prog = vk::Program::compute(c, "test/spin.comp", decls, sizeof(uint32_t));
  ASSERT_TRUE(prog.ok());
  auto arena = vk::DescriptorArena::create(c, 1);
  ASSERT_TRUE(arena.ok());
  const vk::Bind binds[] = {vk::Bind::buffer_(0, *buf)};
  auto set = arena->set(c, *prog, binds);
  ASSERT_TRUE(set.ok());
  const uint32_t iterations = 200000;  // ~0.5 s on lavapipe: far beyond the 1 ms timeout
  Status s = c.submitAndWait([&](VkCommandBuffer cmd) {
    vk::dispatch(cmd, *prog, *set, &iterations, sizeof iterations, {64 * 256, 1, 1}, {64, 1, 1});
  });
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::DeviceLost);
  EXPECT_TRUE(c.lost());
  // The context now refuses work instead of reusing a device in an unknown state.
  Status again = c.submitAndWait([](VkCommandBuffer) {});
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().kind, ErrorKind::DeviceLost);
  test::expectNoValidationMessages(c);
  // The finite work is still running; let it end before its buffer is destroyed.
  ASSERT_EQ(vkDeviceWaitIdle(c.device()), VK_SUCCESS);
}

}  // namespace
}  // namespace cumulus
