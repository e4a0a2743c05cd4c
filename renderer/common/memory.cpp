#include "common/memory.hpp"

#include <cstdlib>  // defines __GLIBC__ on glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cumulus {

bool keepLargeAllocationsInTheHeap() {
#if defined(__GLIBC__)
  // 32 MiB is the most glibc accepts on 64 bits (half its arenas' heap size); setting either
  // value fixes both: glibc stops adjusting them itself.
  constexpr int kMmapThreshold = 32 << 20, kTrimThreshold = 256 << 20;
  return mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1;
#else
  return false;
#endif
}

}  // namespace cumulus
