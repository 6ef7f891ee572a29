// Saves and restores the calling thread's SSE control register around calls into the driver.
#pragma once
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace dg::vk {

// The software driver (llvmpipe) may switch the calling thread's SSE control register to
// flush-to-zero / denormals-are-zero. That state leaks into everything the thread computes next
// (and into threads it starts: the video encoder's), so every entry into the driver restores it.
class FpStateGuard {
 public:
#if defined(__SSE__)
  FpStateGuard() : csr_(_mm_getcsr()) {}
  ~FpStateGuard() { _mm_setcsr(csr_); }

 private:
  unsigned csr_;
#endif
};

}  // namespace dg::vk
