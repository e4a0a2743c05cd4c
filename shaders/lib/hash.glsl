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

// A hash's top 24 bits as a number in [0, 1) (exact in float and double).
CUMULUS_FN Real hashUnit24(UInt h) { return Real(h >> 8) * (1.0 / 16777216.0); }
