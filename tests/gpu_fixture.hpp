#pragma once
// GPU tests share one Vulkan context with the Khronos validation layer and synchronization
// validation on. Any warning or error the layer reports during a test fails that test.
#include <gtest/gtest.h>

#include "vk/context.hpp"

namespace cumulus::test {

// Options every GPU test uses: validation and synchronization validation on.
vk::ContextOptions validatedOptions();

// The process-wide validated context (created on first use; a failure aborts the test binary
// with the reason, since no GPU test can run without it).
vk::Context& gpu();

// Fails the current test if `ctx` logged any validation message, listing them, then clears it.
void expectNoValidationMessages(vk::Context& ctx);

class GpuTest : public ::testing::Test {
 protected:
  void SetUp() override { gpu().validationLog().clear(); }
  void TearDown() override { expectNoValidationMessages(gpu()); }
};

}  // namespace cumulus::test
