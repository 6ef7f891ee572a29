// CPU-vs-Vulkan conformance: every kernel on random and real inputs, compared with a stated
// tolerance. Used by `dancegraph conformance` and by the ctest conformance tests.
#pragma once
#include <string>
#include <vector>

#include "compute/backend.h"

namespace dg {

struct ConformanceRow {
  std::string kernel;
  std::string inputs;  // "random" or the real input's name
  int cases = 0;
  double max_error = 0;  // in the kernel's error metric (see tolerance_doc)
  double tolerance = 0;
  std::string tolerance_doc;
  bool pass() const { return max_error <= tolerance; }
};

struct ConformanceOptions {
  unsigned seed = 1;
  std::string data_dir;  // ../shared/data when present: real songs and clips join the cases
  bool quick = false;    // fewer and smaller random cases (unit tests)
};

// `reference` is the CPU backend; `candidate` usually Vulkan. Similarity is also checked against
// a double-precision reference.
std::vector<ConformanceRow> run_conformance(compute::Backend& reference, compute::Backend& candidate,
                                            const ConformanceOptions& options);
std::string format_conformance(const std::vector<ConformanceRow>& rows);

}  // namespace dg
