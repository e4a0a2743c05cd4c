#pragma once
// Process-wide allocation settings, for the binaries' main() (a library must not change them
// behind its caller's back).

namespace cumulus {

// Serves blocks of up to 32 MiB (a frame's image and its readback copy up to 1920 x 1080, the
// particle buffers) from glibc's heap rather than from fresh mmap()s, and keeps up to 256 MB of
// free heap before returning it to the system. A repeated render (the service, `cumulus bench`,
// a sequence) then reuses pages instead of faulting in and zeroing new ones each frame: `cumulus
// bench clouds` (two alternated rounds) cpu.readback 5.6-8.0 -> 2.3 ms, cpu.upload 6.0-8.5 ->
// 3.7-4.3 ms, the whole frame 274-281 -> 253-260 ms. glibc raises its threshold by itself only
// up to the largest mapped block freed so far, which made those figures depend on the size of
// the tables uploaded before (17 December 2026: halving the optical-depth table doubled them).
// Larger blocks are still mapped, and unmapped when freed. False where the C library has no
// such settings (not glibc) or refuses them.
bool keepLargeAllocationsInTheHeap();

}  // namespace cumulus
