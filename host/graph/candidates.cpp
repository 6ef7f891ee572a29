#include "host/graph/candidates.h"

#include <omp.h>
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define DG_AVX512_PREFILTER 1
#endif
#if defined(__AVX2__)
#define DG_AVX2_PREFILTER 1
#endif
#if defined(DG_AVX512_PREFILTER) || defined(DG_AVX2_PREFILTER)
#include <immintrin.h>
#endif

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <future>
#include <mutex>
#include <string>
#include <Eigen/Core>

#include "host/util/error.h"
#include "host/graph/descriptors.h"
#include "host/util/interrupt.h"

namespace dg {

// ---- per-row top-k ---------------------------------------------------------------------------

namespace {
template <class A, class B>
bool better(const A& a, const B& b) {
  return a.similarity != b.similarity ? a.similarity > b.similarity : a.to < b.to;
}
}  // namespace

RowTopK::RowTopK(int64_t frames, int keep)
    : keep_(keep), slots_(static_cast<size_t>(frames) * keep), filled_(frames, 0),
      bar_(std::make_unique<std::atomic<float>[]>(static_cast<size_t>(frames))) {
  for (int64_t f = 0; f < frames; ++f) bar_[f].store(-std::numeric_limits<float>::infinity(), std::memory_order_relaxed);
}

// A full row is a heap with its worst candidate first (each slot worse than the two after it):
// a replacement moves the new candidate down past the worse of its two successors, about log2(k)
// steps, where finding the worst again took a scan of all k slots (a third of the pass's scan
// time at 50k frames, and more with MPI, where every rank fills its own rows).
void RowTopK::sift_down(Slot* row, Slot s) const {
  int i = 0;
  for (;;) {
    int child = 2 * i + 1;
    if (child >= keep_) break;
    if (child + 1 < keep_ && better(row[child], row[child + 1])) ++child;  // the worse successor
    if (!better(s, row[child])) break;
    row[i] = row[child];
    i = child;
  }
  row[i] = s;
}

// Once a row is full most candidates lose to its worst at once (near-duplicate libraries send
// dozens per row); only a replacement reorders the row.
void RowTopK::insert(const Transition& c) {
  Slot* row = &slots_[static_cast<size_t>(c.from) * keep_];
  uint16_t& k = filled_[c.from];
  if (k < keep_) {
    row[k++] = {c.to, c.similarity};
    if (k == keep_) {
      std::make_heap(row, row + keep_, [](const Slot& a, const Slot& b) { return better(a, b); });
      bar_[c.from].store(row[0].similarity, std::memory_order_relaxed);
    }
    return;
  }
  // The bar (dense, in cache) answers most without touching the row's slots.
  if (c.similarity < bar(c.from)) return;
  if (!better(c, row[0])) return;
  sift_down(row, {c.to, c.similarity});
  bar_[c.from].store(row[0].similarity, std::memory_order_relaxed);
}

std::vector<Transition> RowTopK::collect() const {
  size_t count = 0;
  for (uint16_t k : filled_) count += k;
  std::vector<Transition> all;
  all.reserve(count);  // exactly: growing by doubling would hold up to twice the candidates at once
  for (size_t f = 0; f < filled_.size(); ++f)
    for (int i = 0; i < filled_[f]; ++i) {
      const Slot& s = slots_[f * keep_ + i];
      all.push_back({static_cast<uint32_t>(f), s.to, 0, s.similarity});
    }
  return all;
}

std::vector<Transition> RowTopK::take() {
  std::vector<Transition> all = collect();
  std::vector<Slot>().swap(slots_);
  return all;
}

void RowTopK::pack_rows(int64_t begin, int64_t end, std::vector<uint8_t>& out) const {
  const uint32_t header[2] = {static_cast<uint32_t>(begin), static_cast<uint32_t>(end - begin)};
  size_t kept = 0;
  for (int64_t f = begin; f < end; ++f) kept += filled_[f];
  out.resize(sizeof header + (end - begin) * sizeof(uint16_t) + kept * sizeof(Slot));
  std::memcpy(out.data(), header, sizeof header);
  std::memcpy(out.data() + sizeof header, filled_.data() + begin, (end - begin) * sizeof(uint16_t));
  uint8_t* at = out.data() + sizeof header + (end - begin) * sizeof(uint16_t);
  for (int64_t f = begin; f < end; ++f) {
    std::memcpy(at, &slots_[f * keep_], filled_[f] * sizeof(Slot));
    at += filled_[f] * sizeof(Slot);
  }
}

size_t RowTopK::insert_packed(const uint8_t* bytes, size_t size) {
  uint32_t header[2];
  if (size < sizeof header) throw std::logic_error("RowTopK::insert_packed: a truncated top-k");
  std::memcpy(header, bytes, sizeof header);
  const uint64_t begin = header[0], rows = header[1];
  if (begin + rows > filled_.size()) throw std::logic_error("RowTopK::insert_packed: rows past this top-k's");
  size_t at = sizeof header;
  if (size - at < rows * sizeof(uint16_t)) throw std::logic_error("RowTopK::insert_packed: a truncated top-k");
  std::vector<uint16_t> counts(rows);
  std::memcpy(counts.data(), bytes + at, rows * sizeof(uint16_t));
  at += rows * sizeof(uint16_t);
  for (uint64_t r = 0; r < rows; ++r) {
    if (size - at < counts[r] * sizeof(Slot)) throw std::logic_error("RowTopK::insert_packed: a truncated top-k");
    for (int i = 0; i < counts[r]; ++i, at += sizeof(Slot)) {
      Slot s;
      std::memcpy(&s, bytes + at, sizeof(Slot));
      insert({static_cast<uint32_t>(begin + r), s.to, 0, s.similarity});
    }
  }
  return at;
}

int64_t RowTopK::count() const {
  int64_t count = 0;
  for (uint16_t k : filled_) count += k;
  return count;
}

int RowTopK::best(int64_t f, int k, Transition* out) {
  Slot* row = slots_.data() + f * keep_;
  const int filled = filled_[f];
  // Sorted worst first, a full row is still a heap (each slot worse than those after it).
  const auto worse = [](const Slot& a, const Slot& b) { return better(b, a); };
  if (!std::is_sorted(row, row + filled, worse)) std::sort(row, row + filled, worse);
  const int m = std::min(k, filled);
  for (int i = 0; i < m; ++i) out[i] = {static_cast<uint32_t>(f), row[filled - 1 - i].to, 0, row[filled - 1 - i].similarity};
  return m;
}

// ---- row prefilter ---------------------------------------------------------------------------

namespace {
// The prefilter's rule for column j, one column at a time: it reaches what it needs and beats its
// row neighbours (at a clip boundary, by what it needs alone). Branch-free, so that the portable
// loop vectorises.
inline uint8_t worth_testing(const RowScan& s, int64_t j) {
  const float v = s.row[j];
  const uint8_t inner = s.interior[j];
  const uint8_t beats_row = (v > s.row[j - inner]) & (v >= s.row[j + inner]);
  return (v >= std::min(s.row_need, s.col_need[j])) & (beats_row | (inner ^ 1));
}
}  // namespace

float prefilter_row_portable(const RowScan& s, std::vector<int64_t>& marked) {
  const float m = Eigen::Map<const Eigen::ArrayXf>(s.row + s.j0, s.c1 - s.j0).maxCoeff();
  if (m < s.threshold) return m;
  // A vectorised pre-pass marks the pairs worth the full test.
  thread_local std::vector<uint8_t> mask;
  mask.assign(s.c1 - s.j0, 0);
  for (int64_t j = s.j0; j < s.c1; ++j) mask[j - s.j0] = worth_testing(s, j);
  for (int64_t j = s.j0; j < s.c1; ++j)
    if (mask[j - s.j0]) marked.push_back(j);
  return m;
}

#if defined(DG_AVX512_PREFILTER)
// One pass over the row, 16 pairs at a time: the row maximum, and a bit mask of the pairs that
// reach what they need. Only where some do are they tested against their row neighbours.
// j0 >= 1 and the one-column halo keep row[j - 1] in the tile; row[j + 1] is loaded only where
// it exists (j + 1 < hc1).
float prefilter_row_avx512(const RowScan& s, std::vector<int64_t>& marked) {
  const float* row = s.row;
  __m512 vmax = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  const __m512 vrow_need = _mm512_set1_ps(s.row_need);
  for (int64_t j = s.j0; j < s.c1; j += 16) {
    const int64_t cnt = std::min<int64_t>(16, s.c1 - j);
    const __mmask16 lane = static_cast<__mmask16>(cnt == 16 ? 0xFFFF : (1u << cnt) - 1);
    const __m512 v = _mm512_maskz_loadu_ps(lane, row + j);
    vmax = _mm512_mask_max_ps(vmax, lane, vmax, v);
    const __m512 need = _mm512_min_ps(vrow_need, _mm512_maskz_loadu_ps(lane, s.col_need + j));
    unsigned bits = _mm512_mask_cmp_ps_mask(lane, v, need, _CMP_GE_OQ);
    if (!bits) continue;  // most spans of most rows
    const int64_t cnt_r = std::min<int64_t>(16, s.hc1 - (j + 1));
    const __mmask16 lane_r = static_cast<__mmask16>(cnt_r >= 16 ? 0xFFFF : (1u << cnt_r) - 1);
    const __m512 l = _mm512_maskz_loadu_ps(lane, row + j - 1);
    const __m512 rr = _mm512_maskz_loadu_ps(lane_r, row + j + 1);
    const __m128i inner_bytes = _mm_maskz_loadu_epi8(lane, s.interior + j);
    const __mmask16 inner = _mm_test_epi8_mask(inner_bytes, inner_bytes);
    const __mmask16 beats_row = _mm512_cmp_ps_mask(v, l, _CMP_GT_OQ) & _mm512_cmp_ps_mask(v, rr, _CMP_GE_OQ);
    bits &= beats_row | static_cast<__mmask16>(~inner);
    while (bits) {
      marked.push_back(j + __builtin_ctz(bits));
      bits &= bits - 1;
    }
  }
  return _mm512_reduce_max_ps(vmax);
}
bool have_avx512_prefilter() { return true; }
#else
float prefilter_row_avx512(const RowScan&, std::vector<int64_t>&) {
  throw std::logic_error("prefilter_row_avx512: this build does not target AVX-512");
}
bool have_avx512_prefilter() { return false; }
#endif

#if defined(DG_AVX2_PREFILTER)
// The same pass 8 pairs at a time with AVX2, for the many x86 machines without AVX-512 (where the
// portable loop took as long as the similarity's own arithmetic). Full spans of 8 whose right
// neighbours lie in the halo go through the vector unit; the last few columns take the portable
// test one by one, so no load reaches past the halo.
float prefilter_row_avx2(const RowScan& s, std::vector<int64_t>& marked) {
  const float* row = s.row;
  __m256 vmax = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  const __m256 vrow_need = _mm256_set1_ps(s.row_need);
  int64_t j = s.j0;
  for (; j + 8 <= s.c1 && j + 9 <= s.hc1; j += 8) {
    const __m256 v = _mm256_loadu_ps(row + j);
    vmax = _mm256_max_ps(vmax, v);
    const __m256 need = _mm256_min_ps(vrow_need, _mm256_loadu_ps(s.col_need + j));
    unsigned bits = static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(v, need, _CMP_GE_OQ)));
    if (!bits) continue;  // most spans of most rows
    const __m256 l = _mm256_loadu_ps(row + j - 1), rr = _mm256_loadu_ps(row + j + 1);
    const unsigned beats_row = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_and_ps(_mm256_cmp_ps(v, l, _CMP_GT_OQ), _mm256_cmp_ps(v, rr, _CMP_GE_OQ))));
    int64_t inner_bytes;
    std::memcpy(&inner_bytes, s.interior + j, 8);
    const __m128i zero = _mm_cmpeq_epi8(_mm_cvtsi64_si128(inner_bytes), _mm_setzero_si128());
    const unsigned boundary = static_cast<unsigned>(_mm_movemask_epi8(zero)) & 0xFFu;  // frames at a clip edge
    bits &= beats_row | boundary;
    while (bits) {
      marked.push_back(j + __builtin_ctz(bits));
      bits &= bits - 1;
    }
  }
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, vmax);
  float m = *std::max_element(lanes, lanes + 8);
  for (; j < s.c1; ++j) {
    m = std::max(m, row[j]);
    if (worth_testing(s, j)) marked.push_back(j);
  }
  return m;
}
bool have_avx2_prefilter() { return true; }
#else
float prefilter_row_avx2(const RowScan&, std::vector<int64_t>&) {
  throw std::logic_error("prefilter_row_avx2: this build does not target AVX2");
}
bool have_avx2_prefilter() { return false; }
#endif

namespace {

float prefilter_row(const RowScan& s, std::vector<int64_t>& marked) {
#if defined(DG_AVX512_PREFILTER)
  return prefilter_row_avx512(s, marked);
#elif defined(DG_AVX2_PREFILTER)
  return prefilter_row_avx2(s, marked);
#else
  return prefilter_row_portable(s, marked);
#endif
}

// ---- the tiled pass --------------------------------------------------------------------------

// The descriptors of tile blocks, computed when a tile needs them and dropped when the least
// recently used: all of them at a million frames are 408 MB, more than the rest of the pass. Block
// b holds the rows of its tile side with their one-frame halo, [b B - 1, (b + 1) B + 1) within
// the library, which is what a tile's rows or columns read. A tile holds its blocks while it
// works, so a block dropped meanwhile lives on until that tile is done.
class DescriptorBlocks {
 public:
  using Block = std::shared_ptr<const std::vector<float>>;
  DescriptorBlocks(const MotionLibrary& lib, double alpha, int64_t side, size_t capacity)
      : lib_(lib), alpha_(alpha), side_(side), n_(lib.frames()), capacity_(std::max<size_t>(capacity, 2)) {}
  // Rows [first_row(b), ...) of block b.
  int64_t first_row(int64_t b) const { return std::max<int64_t>(0, b * side_ - 1); }
  Block get(int64_t b) {
    std::lock_guard<std::mutex> lock(mu_);
    ++clock_;
    for (Entry& e : entries_)
      if (e.block == b) {
        e.used = clock_;
        return e.rows;
      }
    const int64_t r0 = first_row(b), r1 = std::min(n_, (b + 1) * side_ + 1);
    auto rows = std::make_shared<std::vector<float>>(static_cast<size_t>((r1 - r0) * kDescriptorDim));
    pose_descriptor_rows(lib_, alpha_, r0, r1, rows->data());
    ++computed_;
    if (entries_.size() >= capacity_) {
      auto oldest = std::min_element(entries_.begin(), entries_.end(), [](const Entry& x, const Entry& y) { return x.used < y.used; });
      *oldest = {b, clock_, rows};
    } else {
      entries_.push_back({b, clock_, rows});
    }
    return rows;
  }
  int64_t computed() const { return computed_; }

 private:
  struct Entry {
    int64_t block;
    uint64_t used;
    Block rows;
  };
  const MotionLibrary& lib_;
  double alpha_;
  int64_t side_, n_;
  size_t capacity_;
  std::mutex mu_;
  std::vector<Entry> entries_;
  uint64_t clock_ = 0;
  int64_t computed_ = 0;
};

// Tile (r, c): rows [r0, r1) and columns [c0, c1), computed with a one-frame halo
// [hr0, hr1) x [hc0, hc1) so that each pair's eight neighbours are at hand.
struct TileBounds {
  int64_t r0, r1, c0, c1, hr0, hr1, hc0, hc1;
};

struct CandidatePass {
  CandidatePass(const MotionLibrary& lib, const GraphParams& params, double fps, compute::Backend& backend,
                const ProgressFn& progress, int rank, int ranks);
  TileBounds bounds(int64_t r, int64_t c) const;
  void compute_tile(int64_t r, int64_t c, std::vector<float>& s);
  void scan_tile(int64_t r, int64_t c, const std::vector<float>& s, int64_t i_begin, int64_t i_end,
                 std::vector<Transition>& local, double& local_best);
  void flush(std::vector<Transition>& local, int64_t r, int64_t c);
  void tile_done();
  void run_parallel_tiles();
  void run_serial_tiles();
  void run_fused_tiles();
  void merge_best(double local_best) {
    std::lock_guard<std::mutex> lock(merge);
    best_sim = std::max(best_sim, local_best);
  }

  const GraphParams& p;
  compute::Backend& backend;
  const ProgressFn& progress;
  int64_t n = 0;
  DescriptorBlocks desc;
  std::vector<int32_t> clip_end;  // one past the last frame of each frame's clip (equal: one clip); the device's too
  std::vector<uint8_t> interior;  // 1 where both neighbours of a frame lie in its clip
  int64_t gap = 0, B = 0, nb = 0;
  std::vector<std::pair<int32_t, int32_t>> tiles;  // (tile row, tile column): 850k of them at 1M frames
  RowTopK top;
  std::vector<std::mutex> block_lock;  // per tile row block: RowTopK's rows of that block
  std::atomic<int64_t> done{0};
  std::atomic<double> flops{0};
  std::atomic<bool> stop{false};       // interrupted: the remaining tiles are skipped
  std::mutex merge;
  double best_sim = -1e30;
  double seconds_waiting = 0, seconds_merging = 0;  // the fused path: host waits for the device, host merges
  Stopwatch since_report;
};

CandidatePass::CandidatePass(const MotionLibrary& lib, const GraphParams& params, double fps,
                             compute::Backend& be, const ProgressFn& pr, int rank, int ranks)
    : p(params), backend(be), progress(pr), n(lib.frames()), desc(lib, params.alpha, params.tile_side(be.traits()), kDescriptorBlocksHeld),
      clip_end(n), interior(n, 0), top(n, params.candidate_factor * params.max_out) {
  for (size_t c = 0; c < lib.clips.size(); ++c)
    for (size_t f = 0; f < lib.clips[c].size(); ++f) clip_end[lib.offset[c] + f] = lib.offset[c] + lib.clips[c].size();
  for (int64_t f = 1; f + 1 < n; ++f) interior[f] = clip_end[f - 1] == clip_end[f] && f + 1 < clip_end[f];
  gap = static_cast<int64_t>(std::llround(p.min_gap * fps));
  B = p.tile_side(backend.traits());
  nb = (n + B - 1) / B;
  int64_t t = 0;
  for (int64_t r = 0; r < nb; ++r)
    for (int64_t c = r; c < nb; ++c, ++t)
      if (t % ranks == rank) tiles.push_back({static_cast<int32_t>(r), static_cast<int32_t>(c)});
  // Each rank's tiles in the order the descriptor cache serves (a band at a time, column by column).
  std::sort(tiles.begin(), tiles.end(), [](const auto& a, const auto& b) {
    const int64_t band_a = a.first / kDescriptorBandRows, band_b = b.first / kDescriptorBandRows;
    return band_a != band_b ? band_a < band_b : a.second != b.second ? a.second < b.second : a.first < b.first;
  });
  block_lock = std::vector<std::mutex>(static_cast<size_t>(nb));
}

TileBounds CandidatePass::bounds(int64_t r, int64_t c) const {
  TileBounds t;
  t.r0 = r * B, t.r1 = std::min(n, t.r0 + B), t.c0 = c * B, t.c1 = std::min(n, t.c0 + B);
  t.hr0 = std::max<int64_t>(0, t.r0 - 1), t.hr1 = std::min(n, t.r1 + 1);
  t.hc0 = std::max<int64_t>(0, t.c0 - 1), t.hc1 = std::min(n, t.c1 + 1);
  return t;
}

// A tile's similarities, with its halo, into s.
void CandidatePass::compute_tile(int64_t r, int64_t c, std::vector<float>& s) {
  const TileBounds t = bounds(r, c);
  const int64_t rows = t.hr1 - t.hr0, cols = t.hc1 - t.hc0;
  s.resize(rows * cols);
  const DescriptorBlocks::Block x = desc.get(r), y = desc.get(c);
  compute::SimilarityInput in{std::span<const float>(x->data(), rows * kDescriptorDim), rows,
                              std::span<const float>(y->data(), cols * kDescriptorDim), cols, kDescriptorDim};
  compute::SimilarityOutput out{s};
  backend.similarity(in, out);
  double f = flops.load();
  while (!flops.compare_exchange_weak(f, f + 2.0 * rows * cols * kDescriptorDim)) {
  }
}

// Both directions of the tile's maxima into the rows' top-k, under the locks of their blocks.
void CandidatePass::flush(std::vector<Transition>& local, int64_t r, int64_t c) {
  {
    std::lock_guard<std::mutex> lock(block_lock[r]);
    for (auto& x : local) top.insert(x);
  }
  {
    std::lock_guard<std::mutex> lock(block_lock[c]);
    for (auto& x : local) top.insert({x.to, x.from, 0, x.similarity});
  }
  local.clear();
}

// The candidates of the tile's rows [i_begin, i_end) from its similarities s, into the top-k.
void CandidatePass::scan_tile(int64_t r, int64_t c, const std::vector<float>& s, int64_t i_begin, int64_t i_end,
                              std::vector<Transition>& local, double& local_best) {
  const TileBounds t = bounds(r, c);
  const int64_t c0 = t.c0, c1 = t.c1, hr0 = t.hr0, hc0 = t.hc0, hc1 = t.hc1, cols = hc1 - hc0;
  // What a pair must reach to be queued, per row and per column: the threshold, or a full row's
  // bar as it stands now. A pair is queued when it reaches the lower of its row's and its
  // column's, i.e. it could enter either row.
  const float th = static_cast<float>(p.threshold);
  thread_local std::vector<float> need_snapshot;
  thread_local std::vector<int64_t> marked;
  need_snapshot.resize(static_cast<size_t>((i_end - i_begin) + (c1 - c0)));
  for (int64_t f = i_begin; f < i_end; ++f) need_snapshot[f - i_begin] = std::max(th, top.bar(f));
  for (int64_t f = c0; f < c1; ++f) need_snapshot[(i_end - i_begin) + (f - c0)] = std::max(th, top.bar(f));
  RowScan scan;
  scan.c1 = c1;
  scan.hc1 = hc1;
  scan.threshold = th;
  scan.col_need = need_snapshot.data() + (i_end - i_begin) - c0;
  scan.interior = interior.data();
  for (int64_t i = i_begin; i < i_end; ++i) {
    // Eligible partners j > i form one contiguous range: past the diagonal and past the min-gap
    // band of i's own clip.
    int64_t j0 = std::max(c0, i + 1);
    if (clip_end[i] > i + 1) j0 = std::max(j0, std::min(i + std::max<int64_t>(gap, 1), int64_t{clip_end[i]}));
    if (j0 >= c1) continue;
    const float* row = s.data() + (i - hr0) * cols - hc0;
    const float* up = row - cols;
    const float* dn = row + cols;
    const bool up_ok = i > 0 && clip_end[i - 1] == clip_end[i], dn_ok = i + 1 < n && clip_end[i + 1] == clip_end[i];
    scan.row = row;
    scan.j0 = j0;
    scan.row_need = need_snapshot[i - i_begin];
    marked.clear();
    const float m = prefilter_row(scan, marked);
    if (m > local_best) local_best = m;
    // A local maximum over the 8 neighbours within the two clips: strict against earlier
    // neighbours, non-strict against later ones (one maximum per plateau).
    for (const int64_t j : marked) {
      const float v = row[j];
      if (v < p.threshold) continue;
      const bool l_ok = j > 0 && clip_end[j - 1] == clip_end[j], r_ok = j + 1 < n && j + 1 < clip_end[j];
      if ((l_ok && row[j - 1] >= v) || (r_ok && row[j + 1] > v)) continue;
      if (up_ok && (up[j] >= v || (l_ok && up[j - 1] >= v) || (r_ok && up[j + 1] >= v))) continue;
      if (dn_ok && (dn[j] > v || (l_ok && dn[j - 1] > v) || (r_ok && dn[j + 1] > v))) continue;
      local.push_back({static_cast<uint32_t>(i), static_cast<uint32_t>(j), 0, v});
    }
  }
  flush(local, r, c);
}

void CandidatePass::tile_done() {
  const int64_t d = ++done;
  if (interrupted()) stop = true;
  if (progress && omp_get_thread_num() == 0 && since_report.seconds() > 1.0) {
    since_report.restart();
    progress("similarity", double(d) / tiles.size());
  }
}

// One tile per thread, computed and scanned while it is in that core's cache.
void CandidatePass::run_parallel_tiles() {
#pragma omp parallel
  {
    std::vector<float> s;
    std::vector<Transition> local;
    double local_best = -1e30;
#pragma omp for schedule(dynamic, 1)
    for (size_t k = 0; k < tiles.size(); ++k) {
      if (stop) continue;
      const int64_t r = tiles[k].first, c = tiles[k].second;
      compute_tile(r, c, s);
      const TileBounds b = bounds(r, c);
      scan_tile(r, c, s, b.r0, b.r1, local, local_best);
      tile_done();
    }
    merge_best(local_best);
  }
}

// The device computes one tile at a time; every core scans a share of its rows (one thread
// alone would bound the build on a fast GPU).
void CandidatePass::run_serial_tiles() {
  std::vector<float> s;
  constexpr int64_t kRowChunk = 64;
  for (const auto& tile : tiles) {
    if (stop) break;
    const int64_t r = tile.first, c = tile.second;  // plain variables: OpenMP regions cannot capture bindings
    compute_tile(r, c, s);
    const TileBounds b = bounds(r, c);
    const int64_t r0 = b.r0, r1 = b.r1;
    const int64_t chunks = (r1 - r0 + kRowChunk - 1) / kRowChunk;
#pragma omp parallel
    {
      std::vector<Transition> local;
      double local_best = -1e30;
#pragma omp for schedule(dynamic, 1)
      for (int64_t k = 0; k < chunks; ++k)
        scan_tile(r, c, s, r0 + k * kRowChunk, std::min(r1, r0 + (k + 1) * kRowChunk), local, local_best);
      merge_best(local_best);
    }
    tile_done();
  }
}

// Fused on the device (Vulkan): each tile's candidates come back alone, and the device works on
// tile k + 1 while this thread merges tile k's into the top-k. Tile k + 1's admission bars are
// read before tile k is merged: lower than they could be, so they filter less, never wrongly.
void CandidatePass::run_fused_tiles() {
  struct Result {
    std::vector<compute::TileMaximum> maxima;
    int64_t count = 0;
    float best = 0;
    std::vector<float> row_need, col_need;
    DescriptorBlocks::Block x, y;  // the tile's descriptors, held while the device reads them
  };
  auto device = [this](size_t k, Result& res) {
    const int64_t r = tiles[k].first, c = tiles[k].second;
    const TileBounds t = bounds(r, c);
    const float th = static_cast<float>(p.threshold);
    res.row_need.resize(static_cast<size_t>(t.r1 - t.r0));
    res.col_need.resize(static_cast<size_t>(t.c1 - t.c0));
    for (int64_t f = t.r0; f < t.r1; ++f) res.row_need[f - t.r0] = std::max(th, top.bar(f));
    for (int64_t f = t.c0; f < t.c1; ++f) res.col_need[f - t.c0] = std::max(th, top.bar(f));
    compute::TileMaximaInput in;
    res.x = desc.get(r);
    res.y = desc.get(c);
    in.x = std::span<const float>(res.x->data(), (t.hr1 - t.hr0) * kDescriptorDim);
    in.y = std::span<const float>(res.y->data(), (t.hc1 - t.hc0) * kDescriptorDim);
    in.dim = kDescriptorDim;
    in.frames = n, in.r0 = t.r0, in.r1 = t.r1, in.c0 = t.c0, in.c1 = t.c1;
    in.clip_end_x = std::span<const int32_t>(clip_end.data() + t.hr0, t.hr1 - t.hr0);
    in.clip_end_y = std::span<const int32_t>(clip_end.data() + t.hc0, t.hc1 - t.hc0);
    in.row_need = res.row_need;
    in.col_need = res.col_need;
    in.threshold = th;
    in.gap = static_cast<int>(gap);
    for (;;) {
      if (res.maxima.empty()) res.maxima.resize(4096);
      compute::TileMaximaOutput out{res.maxima};
      backend.tile_maxima(in, out);
      res.best = out.best_similarity;
      if (out.count <= static_cast<int64_t>(res.maxima.size())) {
        res.count = out.count;
        break;
      }
      res.maxima.resize(static_cast<size_t>(out.count));
    }
    double f = flops.load();
    while (!flops.compare_exchange_weak(f, f + 2.0 * (t.hr1 - t.hr0) * (t.hc1 - t.hc0) * kDescriptorDim)) {
    }
  };
  Result results[2];
  std::vector<Transition> local;
  std::future<void> pending;
  if (!tiles.empty()) pending = std::async(std::launch::async, device, size_t{0}, std::ref(results[0]));
  for (size_t k = 0; k < tiles.size(); ++k) {
    Stopwatch waited;
    pending.get();  // rethrows a device error
    seconds_waiting += waited.seconds();
    Result& res = results[k % 2];
    if (k + 1 < tiles.size() && !stop)
      pending = std::async(std::launch::async, device, k + 1, std::ref(results[(k + 1) % 2]));
    const Stopwatch merging;
    best_sim = std::max(best_sim, static_cast<double>(res.best));
    for (int64_t m = 0; m < res.count; ++m) local.push_back({res.maxima[m].i, res.maxima[m].j, 0, res.maxima[m].similarity});
    flush(local, tiles[k].first, tiles[k].second);
    seconds_merging += merging.seconds();
    tile_done();
    if (stop) {
      if (pending.valid()) pending.wait();
      break;
    }
  }
}

}  // namespace

TileSplit split_tiles(int64_t frames, int64_t tile, int ranks) {
  TileSplit s;
  ranks = std::max(1, ranks);
  s.tile_rows = (frames + tile - 1) / tile;
  s.tiles.assign(static_cast<size_t>(ranks), 0);
  s.work.assign(static_cast<size_t>(ranks), 0.0);
  int64_t t = 0;
  for (int64_t r = 0; r < s.tile_rows; ++r)
    for (int64_t c = r; c < s.tile_rows; ++c, ++t) {
      const size_t k = static_cast<size_t>(t % ranks);
      ++s.tiles[k];
      s.work[k] += c == r ? 0.5 : 1.0;
    }
  double total = 0, most = 0;
  for (double w : s.work) total += w, most = std::max(most, w);
  s.imbalance = total > 0 ? most / (total / ranks) : 1.0;
  return s;
}

RowTopK similarity_candidate_rows(const MotionLibrary& lib, const GraphParams& p, double fps, compute::Backend& backend,
                                  const ProgressFn& progress, CandidateStats* stats, TileShare* share) {
  const int rank = share ? share->rank() : 0, ranks = share ? std::max(1, share->size()) : 1;
  // Frame indices are 32-bit in candidates, transitions and the device's buffers.
  if (lib.frames() > std::numeric_limits<int32_t>::max())
    throw input_error("the motion library has " + std::to_string(lib.frames()) +
                      " frames; a motion graph indexes at most 2^31 - 1");
  CandidatePass pass(lib, p, fps, backend, progress, rank, ranks);
  const compute::BackendTraits traits = backend.traits();
  if (traits.fused_candidates) pass.run_fused_tiles();
  else if (traits.concurrent_calls) pass.run_parallel_tiles();
  else pass.run_serial_tiles();
  throw_if_interrupted();
  if (progress) progress("similarity", 1.0);
  double flops = pass.flops.load(), best = pass.best_sim;
  RowTopK rows = std::move(pass.top);
  if (ranks > 1) {
    flops = share->sum_all(flops);
    best = share->max_all(best);
    // Each rank's top-k of a row holds every candidate of the global top-k that its tiles found,
    // so the top-k of the union is the one-process result: rank 0 adds the others' to its own
    // (the top-k does not depend on the order of insertion).
    // They travel rank by rank in messages of about a megabyte, each packed into (and received
    // into) the same memory: on this machine first touching fresh pages cost more than the copies
    // (at 50k frames one gather of 9 MB, packed and received anew, and its inserts took 0.08 s;
    // these take 0.038 s). Both sides count the messages alike, by rows.
    const int64_t rows_per_message = std::max<int64_t>(1, (int64_t{1} << 20) / (p.candidate_factor * p.max_out * 8 + 2));
    std::vector<uint8_t> message;
    if (rank == 0) {
      for (int from = 1; from < ranks; ++from)
        for (int64_t f = 0; f < pass.n; f += rows_per_message) {
          share->receive_from(from, message);
          if (rows.insert_packed(message.data(), message.size()) != message.size())
            throw Error(ErrorKind::Internal, "MPI: rank " + std::to_string(from) + " sent more than its candidates");
        }
    } else {
      for (int64_t f = 0; f < pass.n; f += rows_per_message) {
        rows.pack_rows(f, std::min(pass.n, f + rows_per_message), message);
        share->send_to_root(message);
      }
      rows = RowTopK(0, p.candidate_factor * p.max_out);  // what it sent, freed: it holds none
    }
  }
  if (stats) {
    stats->flops = flops;
    stats->best_similarity = best;
    stats->split = split_tiles(pass.n, pass.B, ranks);
    stats->fused = traits.fused_candidates;
    stats->seconds_waiting = pass.seconds_waiting;
    stats->seconds_merging = pass.seconds_merging;
    stats->descriptor_blocks_computed = pass.desc.computed();
  }
  return rows;
}

std::vector<Transition> similarity_candidates(const MotionLibrary& lib, const GraphParams& p, double fps,
                                              compute::Backend& backend, const ProgressFn& progress,
                                              CandidateStats* stats, TileShare* share) {
  return similarity_candidate_rows(lib, p, fps, backend, progress, stats, share).take();
}

}  // namespace dg
