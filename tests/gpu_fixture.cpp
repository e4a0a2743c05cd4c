#include "gpu_fixture.hpp"

#include <cstdio>
#include <cstdlib>
#include <memory>

namespace cumulus::test {

vk::ContextOptions validatedOptions() {
  vk::ContextOptions o;
  o.validation = true;
  o.synchronizationValidation = true;
  return o;
}

vk::Context& gpu() {
  static std::unique_ptr<vk::Context> ctx = [] {
    auto r = vk::Context::create(validatedOptions());
    if (!r) {
      std::fprintf(stderr, "cannot create the validated Vulkan context: %s\n", r.error().message.c_str());
      std::abort();
    }
    return std::move(r).value();
  }();
  return *ctx;
}

void expectNoValidationMessages(vk::Context& ctx) {
  auto& log = ctx.validationLog();
  EXPECT_EQ(log.total(), 0u) << "validation layer reported " << log.errors() << " error(s) and " << log.warnings()
                             << " warning(s)";
  for (const auto& m : log.messages()) ADD_FAILURE() << "validation: " << m;
  log.clear();
}

}  // namespace cumulus::test
