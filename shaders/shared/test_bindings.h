// Bindings of shaders/test/fill.comp (Vulkan core tests).
#ifndef CUMULUS_SHARED_TEST_BINDINGS_H
#define CUMULUS_SHARED_TEST_BINDINGS_H
#define TEST_BINDING_IMAGE 0
#define TEST_BINDING_BUFFER 1
#endif
