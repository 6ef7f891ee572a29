// The frame graph's structure: transitions indexed by source frame (CSR), and its largest
// strongly connected component (no dead ends, no endless loops: paper Sec. IV).
#pragma once
#include <cstdint>
#include <vector>

#include "host/graph/transitions.h"

namespace dg {

// Sorts `t` by (from, to) and returns the CSR offsets over n frames (n + 1 entries).
std::vector<uint32_t> index_by_source(int64_t n, std::vector<Transition>& t);

// 1 for the frames of the largest strongly connected component of the graph whose edges are
// each frame's next frame in its clip and its transitions (iterative Tarjan); all 0 when no
// component has two frames.
std::vector<uint8_t> largest_component(int64_t n, const std::vector<int>& clip_of, const std::vector<Transition>& t,
                                       const std::vector<uint32_t>& begin);

}  // namespace dg
