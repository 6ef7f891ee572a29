#include "host/graph/motion_graph.h"

#include <omp.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "compute/error.h"
#include "host/util/atomic_file.h"

namespace dg {

void GraphParams::describe(ParamTable& t) {
  t.add("alpha", "s^2", 0.0, 10.0, &alpha, "weight of the link-velocity term of Eq. 9");
  t.add("threshold", "", -100.0, 1000.0, &threshold, "Eq. 9 similarity a transition must reach (pose term <= 17)");
  t.add("min-gap", "s", 0.0, 60.0, &min_gap, "pairs closer than this within one clip are not transitions");
  t.add("max-out", "", 1, 64, &max_out, "transitions kept per source frame");
  t.add("max-transition", "s", 0.05, 10.0, &max_transition, "longest transition motion");
  t.add("min-transition", "s", 0.0, 5.0, &min_transition, "shortest transition motion");
  t.add("omega-percentile", "%", 50.0, 100.0, &omega_percentile, "percentile of link angular speed taken as the maximum");
  t.add("tile", "frames", 0, 8192, &tile, "similarity tile side (0: 768 on the CPU, 1024 on Vulkan)");
}

void MotionLibrary::index() {
  offset.clear();
  int64_t o = 0;
  for (auto& c : clips) {
    offset.push_back(o);
    o += c.size();
  }
}

std::pair<int, int> MotionLibrary::locate(int64_t g) const {
  auto it = std::upper_bound(offset.begin(), offset.end(), g);
  const int c = static_cast<int>(it - offset.begin()) - 1;
  return {c, static_cast<int>(g - offset[c])};
}

int64_t MotionGraph::next_in_clip(int64_t f) const {
  auto [c, i] = library.locate(f);
  if (i + 1 >= static_cast<int>(library.clips[c].size())) return -1;
  return in_component[f + 1] ? f + 1 : -1;
}

glm::dvec3 link_velocity(const MotionClip& c, int f, int l) {
  const int n = static_cast<int>(c.size());
  const int a = std::max(0, f - 1), b = std::min(n - 1, f + 1);
  if (a == b) return glm::dvec3(0.0);
  return (c.links[b][l] - c.links[a][l]) / double(b - a);
}

std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha) {
  const int64_t n = lib.frames();
  std::vector<float> d(n * kDescriptorDim);
  const double w = std::sqrt(alpha);
  for (size_t ci = 0; ci < lib.clips.size(); ++ci) {
    const MotionClip& c = lib.clips[ci];
    for (size_t f = 0; f < c.size(); ++f) {
      float* row = d.data() + (lib.offset[ci] + f) * kDescriptorDim;
      for (int l = 0; l < kLinks; ++l) {
        const glm::dvec3 v = c.links[f][l];
        const glm::dvec3 vel = link_velocity(c, static_cast<int>(f), l) * c.fps * w;  // per second
        for (int k = 0; k < 3; ++k) {
          row[l * 3 + k] = static_cast<float>(v[k]);
          row[kLinks * 3 + l * 3 + k] = static_cast<float>(vel[k]);
        }
      }
    }
  }
  return d;
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double angle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(a, b) / std::max(1e-12, glm::length(a) * glm::length(b)), -1.0, 1.0));
}


// Keeps the `k` most similar candidates of each source frame (ties: smaller target first).
void keep_top_k(std::vector<Candidate>& c, int k) {
  std::sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) {
    if (a.from != b.from) return a.from < b.from;
    if (a.s != b.s) return a.s > b.s;
    return a.to < b.to;
  });
  size_t w = 0;
  for (size_t i = 0; i < c.size();) {
    size_t j = i;
    while (j < c.size() && c[j].from == c[i].from) ++j;
    for (size_t u = i; u < std::min(j, i + static_cast<size_t>(k)); ++u) c[w++] = c[u];
    i = j;
  }
  c.resize(w);
}

// Largest strongly connected component of the frame graph (iterative Tarjan).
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

void build_csr(MotionGraph& g) {
  const int64_t n = g.library.frames();
  std::sort(g.transitions.begin(), g.transitions.end(),
            [](const Transition& a, const Transition& b) { return a.from != b.from ? a.from < b.from : a.to < b.to; });
  g.out_begin.assign(n + 1, 0);
  for (auto& t : g.transitions) ++g.out_begin[t.from + 1];
  for (int64_t i = 0; i < n; ++i) g.out_begin[i + 1] += g.out_begin[i];
}

std::array<double, kLinks> max_angular_speeds(const MotionLibrary& lib, double percentile) {
  std::array<double, kLinks> out{};
  for (int l = 0; l < kLinks; ++l) {
    std::vector<double> w;
    for (auto& c : lib.clips)
      for (size_t f = 0; f + 1 < c.size(); ++f) w.push_back(angle(c.links[f][l], c.links[f + 1][l]) * c.fps);
    if (w.empty()) continue;
    const size_t k = std::min(w.size() - 1, static_cast<size_t>(percentile / 100.0 * (w.size() - 1)));
    std::nth_element(w.begin(), w.begin() + k, w.end());
    out[l] = std::max(w[k], 0.5);  // at least 0.5 rad/s, so that a still library can still move
  }
  return out;
}

void prune_to_component(MotionGraph& g) {
  const int64_t n = g.library.frames();
  std::vector<int> clip_of(n);
  for (size_t c = 0; c < g.library.clips.size(); ++c)
    for (size_t f = 0; f < g.library.clips[c].size(); ++f) clip_of[g.library.offset[c] + f] = static_cast<int>(c);
  build_csr(g);
  g.in_component = largest_component(n, clip_of, g.transitions, g.out_begin);
  std::vector<Transition> kept;
  for (auto& t : g.transitions)
    if (g.in_component[t.from] && g.in_component[t.to]) kept.push_back(t);
  g.stats.dropped_transitions = static_cast<int64_t>(g.transitions.size() - kept.size());
  g.transitions.swap(kept);
  build_csr(g);
  g.stats.component_frames = std::count(g.in_component.begin(), g.in_component.end(), 1);
  g.stats.dropped_frames = n - g.stats.component_frames;
  g.stats.kept = static_cast<int64_t>(g.transitions.size());
}

}  // namespace

std::vector<std::array<glm::dvec3, kLinks>> transition_links(const MotionLibrary& lib, int64_t a, int64_t b, int T) {
  auto [ca, fa] = lib.locate(a);
  auto [cb, fb] = lib.locate(b);
  const MotionClip& A = lib.clips[ca];
  const MotionClip& B = lib.clips[cb];
  std::vector<std::array<glm::dvec3, kLinks>> out(T + 1);
  for (int l = 0; l < kLinks; ++l) {
    const glm::dvec3 va = A.links[fa][l], vb = B.links[fb][l];
    const glm::dvec3 da = link_velocity(A, fa, l), db = link_velocity(B, fb, l);
    // Eq. 10 with f in frames.
    const double Td = T;
    const glm::dvec3 ca3 = (Td * (db - da) - 2.0 * (vb - va - da * Td)) / (Td * Td * Td);
    const glm::dvec3 cb2 = (-Td * (db - da) + 3.0 * (vb - va - da * Td)) / (Td * Td);
    for (int f = 0; f <= T; ++f) {
      const double x = f;
      glm::dvec3 v = x * x * x * ca3 + x * x * cb2 + x * da + va;
      const double len = glm::length(v);
      out[f][l] = len > 1e-9 ? v / len : (f * 2 < T ? va : vb);
    }
  }
  return out;
}

int transition_duration(const MotionLibrary& lib, int64_t a, int64_t b, const std::array<double, kLinks>& omega_max,
                        int tmin, int tmax) {
  const double fps = lib.clips[lib.locate(a).first].fps;
  auto [ca, fa] = lib.locate(a);
  auto [cb, fb] = lib.locate(b);
  // Lower bound: every link must turn through its angular distance at no more than its maximum.
  double need = tmin;
  for (int l = 0; l < kLinks; ++l)
    need = std::max(need, angle(lib.clips[ca].links[fa][l], lib.clips[cb].links[fb][l]) * fps / omega_max[l]);
  for (int T = std::max(tmin, static_cast<int>(std::ceil(need))); T <= tmax; ++T) {
    auto v = transition_links(lib, a, b, T);
    bool ok = true;
    for (int f = 0; f < T && ok; ++f)
      for (int l = 0; l < kLinks && ok; ++l)
        if (angle(v[f][l], v[f + 1][l]) * fps > omega_max[l] * 1.0000001) ok = false;
    if (ok) return T;
  }
  return 0;
}

std::vector<Candidate> similarity_candidates(const MotionLibrary& lib, const GraphParams& p, double fps,
                                             compute::Backend& backend, const Progress& progress, double* flops_out,
                                             double* best_out) {
  const int64_t n = lib.frames();
  // Similarity tiles with fused candidate extraction: a tile of rows [r0, r1) and columns
  // [c0, c1) is computed with a one-frame halo on every side, so that each pair's eight
  // neighbours are at hand; only local maxima above the threshold leave the tile. Tiles are
  // visited in the upper triangle (Eq. 9 is symmetric) and each maximum yields both directions.
  const std::vector<float> desc = pose_descriptors(lib, p.alpha);
  std::vector<int> clip_of(n);
  for (size_t c = 0; c < lib.clips.size(); ++c)
    for (size_t f = 0; f < lib.clips[c].size(); ++f) clip_of[lib.offset[c] + f] = static_cast<int>(c);
  const int64_t gap = static_cast<int64_t>(std::llround(p.min_gap * fps));
  std::vector<int64_t> clip_end(n);  // one past the last frame of each frame's clip
  for (size_t c = 0; c < lib.clips.size(); ++c)
    for (size_t f = 0; f < lib.clips[c].size(); ++f) clip_end[lib.offset[c] + f] = lib.offset[c] + lib.clips[c].size();
  // 1 where both neighbours of a frame lie in its clip (the row pre-pass may compare with them).
  std::vector<uint8_t> interior(n, 0);
  for (int64_t f = 1; f + 1 < n; ++f) interior[f] = clip_end[f - 1] == clip_end[f] && f + 1 < clip_end[f];
  const int64_t B = p.tile_side(backend.is_vulkan());
  const int64_t nb = (n + B - 1) / B;
  std::vector<std::pair<int64_t, int64_t>> tiles;
  for (int64_t r = 0; r < nb; ++r)
    for (int64_t c = r; c < nb; ++c) tiles.push_back({r, c});
  std::atomic<int64_t> done{0};
  std::atomic<double> flops{0};
  // Each source frame keeps its best `keep` candidates in fixed slots (memory linear in N, no
  // sorting of millions): a tile's maxima are inserted under the lock of their row block.
  const int keep = 4 * p.max_out;
  std::vector<Candidate> slots(static_cast<size_t>(n) * keep);
  std::vector<uint16_t> filled(n, 0);
  std::vector<uint16_t> worst_slot(n, 0);  // of a full row: its worst candidate, the one to beat
  // The similarity of each full row's worst candidate, for the tiles to filter with before
  // anything is queued: it only rises, so a pair strictly below both of its rows' bars can
  // never be kept. Near-duplicate libraries otherwise queue eight local maxima per kept one.
  const auto bar = std::make_unique<std::atomic<float>[]>(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f) bar[f].store(-std::numeric_limits<float>::infinity(), std::memory_order_relaxed);
  std::vector<std::mutex> block_lock(static_cast<size_t>(nb));
  auto better = [](const Candidate& a, const Candidate& b) { return a.s != b.s ? a.s > b.s : a.to < b.to; };
  auto find_worst = [&](const Candidate* row) {
    int worst = 0;
    for (int i = 1; i < keep; ++i)
      if (better(row[worst], row[i])) worst = i;
    return static_cast<uint16_t>(worst);
  };
  // A full row's worst slot, and its similarity as the row's bar.
  auto track_worst = [&](uint32_t from, const Candidate* row) {
    worst_slot[from] = find_worst(row);
    bar[from].store(row[worst_slot[from]].s, std::memory_order_relaxed);
  };
  // The kept set is the best `keep` under a total order, whatever the insertion order. Once a
  // row is full most candidates lose to its worst at once (near-duplicate libraries send dozens
  // per row); only a replacement rescans the row.
  auto insert = [&](const Candidate& c) {
    Candidate* row = &slots[static_cast<size_t>(c.from) * keep];
    uint16_t& k = filled[c.from];
    if (k < keep) {
      row[k++] = c;
      if (k == keep) track_worst(c.from, row);
      return;
    }
    // Most candidates lose to the row's worst on similarity alone: the bar (dense, in cache)
    // answers without touching the row's slots.
    const float row_bar = bar[c.from].load(std::memory_order_relaxed);
    if (c.s < row_bar) return;
    Candidate& worst = row[worst_slot[c.from]];
    if (!better(c, worst)) return;
    worst = c;
    track_worst(c.from, row);
  };
  auto flush = [&](std::vector<Candidate>& local, int64_t r, int64_t c) {
    {
      std::lock_guard<std::mutex> lock(block_lock[r]);
      for (auto& x : local) insert(x);
    }
    {
      std::lock_guard<std::mutex> lock(block_lock[c]);
      for (auto& x : local) insert({x.to, x.from, x.s});
    }
    local.clear();
  };
  std::mutex merge;
  double best_sim = -1e30;
  const bool parallel_tiles = !backend.is_vulkan();
  auto last_report = Clock::now();
  // Tile (r, c): rows [r0, r1) and columns [c0, c1), computed with a one-frame halo
  // [hr0, hr1) x [hc0, hc1).
  struct TileBounds {
    int64_t r0, r1, c0, c1, hr0, hr1, hc0, hc1;
  };
  auto bounds = [&](int64_t r, int64_t c) {
    TileBounds t;
    t.r0 = r * B, t.r1 = std::min(n, t.r0 + B), t.c0 = c * B, t.c1 = std::min(n, t.c0 + B);
    t.hr0 = std::max<int64_t>(0, t.r0 - 1), t.hr1 = std::min(n, t.r1 + 1);
    t.hc0 = std::max<int64_t>(0, t.c0 - 1), t.hc1 = std::min(n, t.c1 + 1);
    return t;
  };
  // A tile's similarities, with its halo, into s.
  auto compute_tile = [&](int64_t r, int64_t c, std::vector<float>& s) {
    const TileBounds t = bounds(r, c);
    const int64_t rows = t.hr1 - t.hr0, cols = t.hc1 - t.hc0;
    s.resize(rows * cols);
    compute::SimilarityInput in{std::span<const float>(desc.data() + t.hr0 * kDescriptorDim, rows * kDescriptorDim), rows,
                                std::span<const float>(desc.data() + t.hc0 * kDescriptorDim, cols * kDescriptorDim), cols,
                                kDescriptorDim};
    compute::SimilarityOutput out{s};
    backend.similarity(in, out);
    double f = flops.load();
    while (!flops.compare_exchange_weak(f, f + 2.0 * rows * cols * kDescriptorDim)) {
    }
  };
  // The candidates of the tile's rows [i_begin, i_end) from its similarities s, into the slots.
  auto scan_tile = [&](int64_t r, int64_t c, const std::vector<float>& s, int64_t i_begin, int64_t i_end,
                       std::vector<Candidate>& local, double& local_best) {
#if !(defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__))
    thread_local std::vector<uint8_t> mask;
#endif
    const TileBounds t = bounds(r, c);
    const int64_t c0 = t.c0, c1 = t.c1, hr0 = t.hr0, hc0 = t.hc0, hc1 = t.hc1, cols = hc1 - hc0;
    // What a pair must reach to be queued, per row and per column: the threshold, or a full
    // row's bar as it stands now (a stale bar filters less, never wrongly). A pair is queued
    // when it reaches the lower of its row's and its column's, i.e. it could enter either row.
    const float th = static_cast<float>(p.threshold);
    thread_local std::vector<float> need_snapshot;
    need_snapshot.resize(static_cast<size_t>((i_end - i_begin) + (c1 - c0)));
    for (int64_t f = i_begin; f < i_end; ++f) need_snapshot[f - i_begin] = std::max(th, bar[f].load(std::memory_order_relaxed));
    for (int64_t f = c0; f < c1; ++f)
      need_snapshot[(i_end - i_begin) + (f - c0)] = std::max(th, bar[f].load(std::memory_order_relaxed));
    const float* const col_need = need_snapshot.data() + (i_end - i_begin) - c0;
    const uint8_t* const inner_of = interior.data();  // plain pointers: the queue's stores cannot alias them
    for (int64_t i = i_begin; i < i_end; ++i) {
      // Eligible partners j > i form one contiguous range: past the diagonal and past the
      // min-gap band of i's own clip. A vectorised maximum over it rejects most rows outright.
      int64_t j0 = std::max(c0, i + 1);
      if (clip_end[i] > i + 1) j0 = std::max(j0, std::min(i + std::max<int64_t>(gap, 1), clip_end[i]));
      if (j0 >= c1) continue;
      const float* row = s.data() + (i - hr0) * cols - hc0;
      const float* up = row - cols;
      const float* dn = row + cols;
      const bool up_ok = i > 0 && clip_of[i - 1] == clip_of[i], dn_ok = i + 1 < n && clip_of[i + 1] == clip_of[i];
      // A local maximum over the 8 neighbours within the two clips: strict against earlier
      // neighbours, non-strict against later ones (one maximum per plateau). The neighbours in
      // the same row come first: along a ridge they reject most pairs.
      auto full_test = [&](int64_t j) {
        const float v = row[j];
        if (v < p.threshold) return;
        const bool l_ok = j > 0 && clip_end[j - 1] == clip_end[j], r_ok = j + 1 < n && j + 1 < clip_end[j];
        if ((l_ok && row[j - 1] >= v) || (r_ok && row[j + 1] > v)) return;
        if (up_ok && (up[j] >= v || (l_ok && up[j - 1] >= v) || (r_ok && up[j + 1] >= v))) return;
        if (dn_ok && (dn[j] > v || (l_ok && dn[j - 1] > v) || (r_ok && dn[j + 1] > v))) return;
        local.push_back({static_cast<uint32_t>(i), static_cast<uint32_t>(j), v});
      };
      const float row_need = need_snapshot[i - i_begin];
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
      // One pass over the row, 16 pairs at a time: the row maximum, and a bit mask of the pairs
      // that reach what they need (the threshold, or a full row's bar). Only where some do are
      // they tested against their row neighbours (at clip boundaries, where those neighbours
      // belong to another clip, they pass), and only the bits left get the full test.
      // j0 > i >= 0 and the one-column halo keep row[j - 1] in the tile; row[j + 1] is loaded
      // only where it exists (j + 1 < hc1).
      __m512 vmax = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
      const __m512 vrow_need = _mm512_set1_ps(row_need);
      for (int64_t j = j0; j < c1; j += 16) {
        const int64_t cnt = std::min<int64_t>(16, c1 - j);
        const __mmask16 lane = static_cast<__mmask16>(cnt == 16 ? 0xFFFF : (1u << cnt) - 1);
        const __m512 v = _mm512_maskz_loadu_ps(lane, row + j);
        vmax = _mm512_mask_max_ps(vmax, lane, vmax, v);
        const __m512 need = _mm512_min_ps(vrow_need, _mm512_maskz_loadu_ps(lane, col_need + j));
        unsigned bits = _mm512_mask_cmp_ps_mask(lane, v, need, _CMP_GE_OQ);
        if (!bits) continue;  // most spans of most rows
        const int64_t cnt_r = std::min<int64_t>(16, hc1 - (j + 1));
        const __mmask16 lane_r = static_cast<__mmask16>(cnt_r >= 16 ? 0xFFFF : (1u << cnt_r) - 1);
        const __m512 l = _mm512_maskz_loadu_ps(lane, row + j - 1);
        const __m512 rr = _mm512_maskz_loadu_ps(lane_r, row + j + 1);
        const __m128i inner_bytes = _mm_maskz_loadu_epi8(lane, inner_of + j);
        const __mmask16 inner = _mm_test_epi8_mask(inner_bytes, inner_bytes);
        const __mmask16 beats_row = _mm512_cmp_ps_mask(v, l, _CMP_GT_OQ) & _mm512_cmp_ps_mask(v, rr, _CMP_GE_OQ);
        bits &= beats_row | static_cast<__mmask16>(~inner);
        while (bits) {
          full_test(j + __builtin_ctz(bits));
          bits &= bits - 1;
        }
      }
      const float m = _mm512_reduce_max_ps(vmax);
      if (m > local_best) local_best = m;
#else
      const float m = Eigen::Map<const Eigen::ArrayXf>(row + j0, c1 - j0).maxCoeff();
      if (m > local_best) local_best = m;
      if (m < p.threshold) continue;
      // A vectorised pre-pass marks the pairs that reach what they need and beat their row
      // neighbours (at clip boundaries by what they need alone); only marked pairs get the
      // full test.
      mask.assign(c1 - j0, 0);
      for (int64_t j = j0; j < c1; ++j) {
        const float v = row[j];
        const uint8_t beats_row = (v > row[j - inner_of[j]]) & (v >= row[j + inner_of[j]]);
        mask[j - j0] = (v >= std::min(row_need, col_need[j])) & (beats_row | (inner_of[j] ^ 1));
      }
      for (int64_t j = j0; j < c1; ++j)
        if (mask[j - j0]) full_test(j);
#endif
    }
    flush(local, r, c);
  };
  auto tile_done = [&] {
    const int64_t d = ++done;
    if (progress && omp_get_thread_num() == 0 && since(last_report) > 1.0) {
      last_report = Clock::now();
      progress("similarity", double(d) / tiles.size());
    }
  };
  if (parallel_tiles) {
    // CPU: one tile per thread, computed and scanned while it is in that core's cache.
#pragma omp parallel
    {
      std::vector<float> s;
      std::vector<Candidate> local;
      double local_best = -1e30;
#pragma omp for schedule(dynamic, 1)
      for (size_t t = 0; t < tiles.size(); ++t) {
        const int64_t r = tiles[t].first, c = tiles[t].second;
        compute_tile(r, c, s);
        const TileBounds b = bounds(r, c);
        scan_tile(r, c, s, b.r0, b.r1, local, local_best);
        tile_done();
      }
      std::lock_guard<std::mutex> lock(merge);
      best_sim = std::max(best_sim, local_best);
    }
  } else {
    // Vulkan: the device computes one tile at a time; every core scans a share of its rows
    // (one thread alone would bound the build on a fast GPU).
    std::vector<float> s;
    constexpr int64_t kRowChunk = 64;
    for (const auto& tile : tiles) {
      const int64_t r = tile.first, c = tile.second;  // plain variables: OpenMP regions cannot capture bindings
      compute_tile(r, c, s);
      const TileBounds b = bounds(r, c);
      const int64_t r0 = b.r0, r1 = b.r1;
      const int64_t chunks = (r1 - r0 + kRowChunk - 1) / kRowChunk;
#pragma omp parallel
      {
        std::vector<Candidate> local;
        double local_best = -1e30;
#pragma omp for schedule(dynamic, 1)
        for (int64_t k = 0; k < chunks; ++k)
          scan_tile(r, c, s, r0 + k * kRowChunk, std::min(r1, r0 + (k + 1) * kRowChunk), local, local_best);
        std::lock_guard<std::mutex> lock(merge);
        best_sim = std::max(best_sim, local_best);
      }
      tile_done();
    }
  }
  if (progress) progress("similarity", 1.0);
  std::vector<Candidate> all;
  for (int64_t f = 0; f < n; ++f)
    all.insert(all.end(), slots.begin() + f * keep, slots.begin() + f * keep + filled[f]);
  if (flops_out) *flops_out = flops.load();
  if (best_out) *best_out = best_sim;
  return all;
}

MotionGraph build_motion_graph(MotionLibrary library, const GraphParams& p, const MotionParams& mp,
                               compute::Backend& backend, const Progress& progress) {
  MotionGraph g;
  g.library = std::move(library);
  g.library.index();
  g.params = p;
  g.motion_params = mp;
  const int64_t n = g.library.frames();
  g.stats.frames = n;
  g.stats.backend = backend.name();
  if (n < 2) throw input_error("the motion library has fewer than two frames");
  if (p.min_transition > p.max_transition) throw usage_error("--min-transition must not exceed --max-transition");
  if (p.tile != 0 && p.tile < 64) throw usage_error("--tile: " + std::to_string(p.tile) + " is out of range (0 for the backend's choice, or 64..8192)");
  g.omega_max = max_angular_speeds(g.library, p.omega_percentile);

  auto t0 = Clock::now();
  double flops = 0, best_sim = 0;
  std::vector<Candidate> all = similarity_candidates(g.library, p, mp.fps, backend, progress, &flops, &best_sim);
  g.stats.seconds_similarity = since(t0);
  g.stats.gflops = flops / std::max(1e-9, g.stats.seconds_similarity) * 1e-9;
  g.stats.best_similarity = best_sim;
  g.stats.candidates = static_cast<int64_t>(all.size());
  if (all.empty())
    throw input_error("no pair of frames reaches the similarity threshold " + format_number(p.threshold) +
                      " (the most similar pair scores " + format_number(best_sim) + "; try --threshold " +
                      format_number(std::floor(best_sim * 0.98 * 100) / 100) + ")");

  // Transition durations (Eq. 10 and the angular-speed limit); keep the max_out most similar
  // feasible transitions of each source frame.
  t0 = Clock::now();
  keep_top_k(all, p.max_out * 2);
  const int tmin = std::max(2, static_cast<int>(std::lround(p.min_transition * mp.fps)));
  const int tmax = std::max(tmin, static_cast<int>(std::lround(p.max_transition * mp.fps)));
#pragma omp parallel for schedule(dynamic, 64)
  for (size_t i = 0; i < all.size(); ++i)
    all[i].duration = static_cast<uint16_t>(transition_duration(g.library, all[i].from, all[i].to, g.omega_max, tmin, tmax));
  std::vector<Candidate> feasible;
  for (auto& c : all) {
    if (c.duration == 0) ++g.stats.too_fast;
    else feasible.push_back(c);
  }
  keep_top_k(feasible, p.max_out);
  for (auto& c : feasible) g.transitions.push_back({c.from, c.to, c.duration, c.s});
  g.stats.seconds_transitions = since(t0);

  t0 = Clock::now();
  prune_to_component(g);
  g.stats.seconds_prune = since(t0);
  if (g.stats.component_frames < 2)
    throw input_error("the motion graph has no strongly connected part: the transitions found (" +
                      std::to_string(g.stats.candidates) + ") never lead back; try a lower --threshold than " +
                      format_number(p.threshold));
  return g;
}

// ---- file format -------------------------------------------------------------------------

namespace {

constexpr char kMagic[8] = {'D', 'G', 'R', 'A', 'P', 'H', '\r', '\n'};

struct Writer {
  std::string buf;
  template <class T>
  void put(const T& v) { buf.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    buf += s;
  }
};

struct Reader {
  const std::string& buf;
  size_t pos = 0;
  std::string path;
  template <class T>
  T get() {
    if (pos + sizeof(T) > buf.size()) throw input_error(path + ": truncated motion-graph file");
    T v;
    std::memcpy(&v, buf.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string str() {
    const uint32_t n = get<uint32_t>();
    if (pos + n > buf.size()) throw input_error(path + ": truncated motion-graph file");
    std::string s = buf.substr(pos, n);
    pos += n;
    return s;
  }
};

nlohmann::json params_json(const MotionGraph& g) {
  GraphParams gp = g.params;
  MotionParams mp = g.motion_params;
  ParamTable a("graph"), b("motion");
  gp.describe(a);
  mp.describe(b);
  nlohmann::json j;
  for (auto& s : a.specs()) j["graph"][s.name] = a.get(s.name);
  for (auto& s : b.specs()) j["motion"][s.name] = b.get(s.name);
  j["motion"]["units"] = mp.units;
  j["motion"]["mapping"] = mp.mapping;
  return j;
}

}  // namespace

void save_motion_graph(const std::string& path, const MotionGraph& g) {
  Writer w;
  w.buf.append(kMagic, 8);
  w.put<uint32_t>(kGraphFileVersion);
  w.str(params_json(g).dump());
  w.put<uint32_t>(static_cast<uint32_t>(g.library.clips.size()));
  for (auto& c : g.library.clips) {
    std::error_code ec;
    auto abs = std::filesystem::absolute(c.path, ec);
    w.str(ec ? c.path : abs.string());
    w.put<uint64_t>(c.content_hash);
    w.put<uint64_t>(c.size());
  }
  w.put<uint64_t>(g.transitions.size());
  for (auto& t : g.transitions) {
    w.put(t.from);
    w.put(t.to);
    w.put(t.duration);
    w.put(t.similarity);
  }
  w.put<uint64_t>(fnv1a(w.buf.data(), w.buf.size()));
  write_file_atomic(path, w.buf);
}

GraphFileContents parse_motion_graph_file(const std::string& buf, const std::string& path) {
  if (buf.size() < 20 || std::memcmp(buf.data(), kMagic, 8) != 0)
    throw input_error(path + ": not a dancegraph motion-graph file (.dgraph)");
  uint64_t stored;
  std::memcpy(&stored, buf.data() + buf.size() - 8, 8);
  Reader r{buf, 8, path};
  const uint32_t version = r.get<uint32_t>();
  if (version != kGraphFileVersion)
    throw input_error(path + ": motion-graph file version " + std::to_string(version) + ", this dancegraph reads version " +
                      std::to_string(kGraphFileVersion) + "; rebuild it with dancegraph graph");
  if (fnv1a(buf.data(), buf.size() - 8) != stored) throw input_error(path + ": the motion-graph file is damaged (checksum mismatch)");
  GraphFileContents out;
  nlohmann::json pj;
  try {
    pj = nlohmann::json::parse(r.str());
    ParamTable a("graph"), b("motion");
    out.params.describe(a);
    out.motion_params.describe(b);
    for (auto& [k, v] : pj.at("graph").items()) a.set(k, format_number(v.get<double>()));
    for (auto& [k, v] : pj.at("motion").items())
      if (v.is_number()) b.set(k, format_number(v.get<double>()));
    out.motion_params.units = pj["motion"].value("units", "");
    if (pj["motion"].contains("mapping")) out.motion_params.mapping = pj["motion"]["mapping"].get<std::map<std::string, std::string>>();
  } catch (const Error&) {
    throw input_error(path + ": damaged parameter block");
  } catch (const std::exception&) {
    throw input_error(path + ": damaged parameter block");
  }
  const uint32_t nclips = r.get<uint32_t>();
  if (nclips == 0 || nclips > buf.size()) throw input_error(path + ": damaged clip table");
  uint64_t frames = 0;
  for (uint32_t i = 0; i < nclips; ++i) {
    GraphFileContents::Clip c;
    c.path = r.str();
    c.hash = r.get<uint64_t>();
    c.frames = r.get<uint64_t>();
    if (c.frames < 2 || c.frames > (1ull << 31)) throw input_error(path + ": damaged clip table");
    frames += c.frames;
    out.clips.push_back(std::move(c));
  }
  if (frames > (1ull << 32)) throw input_error(path + ": damaged clip table");
  const uint64_t nt = r.get<uint64_t>();
  if (nt > buf.size() / 14) throw input_error(path + ": damaged transition table");
  for (uint64_t i = 0; i < nt; ++i) {
    Transition t;
    t.from = r.get<uint32_t>();
    t.to = r.get<uint32_t>();
    t.duration = r.get<uint16_t>();
    t.similarity = r.get<float>();
    if (t.from >= frames || t.to >= frames || t.duration == 0) throw input_error(path + ": damaged transition table");
    out.transitions.push_back(t);
  }
  if (r.pos != buf.size() - 8) throw input_error(path + ": damaged motion-graph file (trailing bytes)");
  return out;
}

MotionGraph load_motion_graph(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw input_error(path + ": cannot open the motion-graph file");
  std::string buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  GraphFileContents fc = parse_motion_graph_file(buf, path);
  MotionGraph g;
  g.params = fc.params;
  g.motion_params = fc.motion_params;
  for (auto& c : fc.clips) {
    std::error_code ec;
    if (!std::filesystem::exists(c.path, ec))
      throw input_error(path + ": source clip " + c.path + " is missing; rebuild the graph");
    if (hash_file(c.path) != c.hash)
      throw input_error(path + ": source clip " + c.path + " has changed since the graph was built; rebuild the graph");
    MotionClip clip = load_motion_clip(c.path, g.motion_params);
    if (clip.size() != c.frames) throw input_error(path + ": source clip " + c.path + " no longer gives the recorded frames");
    g.library.clips.push_back(std::move(clip));
  }
  g.library.index();
  g.transitions = std::move(fc.transitions);
  g.omega_max = max_angular_speeds(g.library, g.params.omega_percentile);
  g.stats.frames = g.library.frames();
  prune_to_component(g);
  return g;
}

}  // namespace dg
