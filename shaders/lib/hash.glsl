// Stateless integer hashing shared by the GPU and the CPU (see shared/prelude.h): the same bits
// on every device, where a trigonometric hash would differ between drivers.

// The "lowbias32" integer finaliser (C. Wellons' constants): a bijection on 32 bits with good
// avalanche, so neighbouring inputs get unrelated outputs.
CUMULUS_FN UInt hashLowbias32(UInt x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
