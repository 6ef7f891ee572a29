// Vectors of many megabytes backed by transparent huge pages where the kernel allows them (the
// "madvise" setting, Debian's default). Touching fresh memory 4 kB at a time costs a page fault
// per page: for the three spectrogram-sized buffers of a 60 s song (126 MB, ~31,000 faults) that
// was about 0.4 s of `dancegraph beats` on this virtual machine; with 2 MB pages it is ~60 faults.
#pragma once
#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dg {

// Asks for huge pages over the 2 MB-aligned part of [p, p + bytes). Only advice: ignored where
// unsupported.
inline void advise_huge_pages(void* p, size_t bytes) {
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
#ifdef MADV_HUGEPAGE
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

// A vector of n copies of value whose storage was advised before its first touch.
template <class T>
std::vector<T> large_vector(size_t n, const T& value = T()) {
  std::vector<T> v;
  v.reserve(n);  // large blocks come straight from mmap, untouched
  advise_huge_pages(v.data(), n * sizeof(T));
  v.assign(n, value);  // within capacity: no reallocation
  return v;
}

}  // namespace dg
