#include "host/graph/components.h"

#include <algorithm>

namespace dg {

std::vector<uint32_t> index_by_source(int64_t n, std::vector<Transition>& t) {
  std::sort(t.begin(), t.end(), [](const Transition& a, const Transition& b) { return a.from != b.from ? a.from < b.from : a.to < b.to; });
  std::vector<uint32_t> begin(n + 1, 0);
  for (auto& x : t) ++begin[x.from + 1];
  for (int64_t i = 0; i < n; ++i) begin[i + 1] += begin[i];
  return begin;
}

std::vector<uint8_t> largest_component(int64_t n, const std::vector<int>& clip_of, const std::vector<Transition>& tr,
                                       const std::vector<uint32_t>& begin) {
  std::vector<int64_t> index(n, -1), low(n, 0), comp(n, -1);
  std::vector<uint8_t> on_stack(n, 0);
  std::vector<int64_t> stack;
  struct Frame { int64_t v; int64_t edge; };
  std::vector<Frame> call;
  int64_t counter = 0, ncomp = 0;
  std::vector<int64_t> comp_size;
  auto edge_target = [&](int64_t v, int64_t e) -> int64_t {
    // Edge 0: the next frame of the clip; edges 1..: transitions.
    if (e == 0) return (v + 1 < n && clip_of[v + 1] == clip_of[v]) ? v + 1 : -1;
    const int64_t t = begin[v] + e - 1;
    return t < static_cast<int64_t>(begin[v + 1]) ? static_cast<int64_t>(tr[t].to) : int64_t{-2};
  };
  for (int64_t s = 0; s < n; ++s) {
    if (index[s] >= 0) continue;
    call.push_back({s, 0});
    index[s] = low[s] = counter++;
    stack.push_back(s);
    on_stack[s] = 1;
    while (!call.empty()) {
      Frame& fr = call.back();
      const int64_t v = fr.v;
      const int64_t w = edge_target(v, fr.edge);
      if (w == -2) {  // all edges done
        if (low[v] == index[v]) {
          int64_t size = 0;
          while (true) {
            const int64_t x = stack.back();
            stack.pop_back();
            on_stack[x] = 0;
            comp[x] = ncomp;
            ++size;
            if (x == v) break;
          }
          comp_size.push_back(size);
          ++ncomp;
        }
        call.pop_back();
        if (!call.empty()) low[call.back().v] = std::min(low[call.back().v], low[v]);
        continue;
      }
      ++fr.edge;
      if (w < 0) continue;
      if (index[w] < 0) {
        index[w] = low[w] = counter++;
        stack.push_back(w);
        on_stack[w] = 1;
        call.push_back({w, 0});
      } else if (on_stack[w]) {
        low[v] = std::min(low[v], index[w]);
      }
    }
  }
  int64_t best = 0;
  for (int64_t c = 1; c < ncomp; ++c)
    if (comp_size[c] > comp_size[best]) best = c;
  std::vector<uint8_t> in(n, 0);
  if (ncomp == 0 || comp_size[best] < 2) return in;
  for (int64_t v = 0; v < n; ++v) in[v] = comp[v] == best;
  return in;
}

}  // namespace dg
