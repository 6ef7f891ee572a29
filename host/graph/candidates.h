// Candidate transitions (paper Sec. IV): the tiled all-pairs similarity pass (Eq. 9) with fused
// extraction of the local maxima above the threshold. Tiles are visited in the upper triangle
// (Eq. 9 is symmetric) and each maximum yields both directions; each source frame keeps its best
// candidates in a bounded per-row top-k, so the N x N matrix is never held.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "compute/backend.h"
#include "host/graph/graph_params.h"
#include "host/graph/transitions.h"
#include "host/util/progress.h"

namespace dg {

// Each source frame's best `keep` candidates in fixed slots (memory linear in N, no sorting of
// millions), under a total order (higher similarity, then smaller target) whatever the order of
// insertion. insert() on one row must not run concurrently with another insert() on that row.
class RowTopK {
 public:
  RowTopK(int64_t frames, int keep);
  // The similarity a candidate of row f must reach to be kept: -inf until the row is full, then
  // its worst kept candidate's. It only rises, so a stale value filters less, never wrongly.
  float bar(int64_t f) const { return bar_[f].load(std::memory_order_relaxed); }
  void insert(const Transition& c);
  std::vector<Transition> collect() const;  // by source frame

 private:
  void track_worst(uint32_t from, const Transition* row);
  int keep_;
  std::vector<Transition> slots_;
  std::vector<uint16_t> filled_, worst_slot_;
  std::unique_ptr<std::atomic<float>[]> bar_;
};

// One row of a similarity tile, for the prefilter that finds the columns worth the full
// 8-neighbour test. Pointers are indexed by global frame.
struct RowScan {
  const float* row = nullptr;        // the row's similarities (row[j], j in the tile's halo)
  int64_t j0 = 0, c1 = 0;            // eligible columns [j0, c1); j0 >= 1
  int64_t hc1 = 0;                   // one past the tile's halo columns
  float threshold = 0;
  float row_need = 0;                // max(threshold, the row's bar)
  const float* col_need = nullptr;   // max(threshold, each column's bar)
  const uint8_t* interior = nullptr; // 1 where both neighbours of a frame lie in its clip (so 0
                                     // where j + 1 >= hc1: that is the library's last frame)
};
// Appends, in increasing order, the columns j in [j0, c1) whose similarity reaches
// min(row_need, col_need[j]) and beats its row neighbours (strictly the left, non-strictly the
// right; frames at a clip boundary skip that test); returns the row's maximum over [j0, c1).
float prefilter_row_portable(const RowScan& s, std::vector<int64_t>& marked);
// The same, 16 columns at a time with AVX-512 (only where the build targets it).
float prefilter_row_avx512(const RowScan& s, std::vector<int64_t>& marked);
bool have_avx512_prefilter();

// A build spread over processes (MPI ranks: host/dist): rank k computes the upper-triangle tiles
// of the tile rows r with r % size == k (block-cyclic over tile rows), and the per-row candidates
// of every rank meet in rank 0, which merges them under the same total order, so the kept set is
// the one-process build's.
class TileShare {
 public:
  virtual ~TileShare() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Rank 0: every rank's candidates, its own included, in rank order; the others: empty.
  virtual std::vector<Transition> gather(const std::vector<Transition>& local) = 0;
  virtual double max_all(double v) = 0;  // over every rank, on every rank
  virtual double sum_all(double v) = 0;
};

struct CandidateStats {
  double flops = 0;
  double best_similarity = -1e30;  // the most similar eligible pair, above threshold or not
  std::vector<int64_t> tiles_per_rank;  // upper-triangle tiles each rank computed (one entry alone)
};
// The candidates of the whole library, by source frame. `progress` hears "similarity". With a
// share of more than one rank, only rank 0 returns them (the others return none).
std::vector<Transition> similarity_candidates(const MotionLibrary& lib, const GraphParams& params, double fps,
                                              compute::Backend& backend, const ProgressFn& progress = {},
                                              CandidateStats* stats = nullptr, TileShare* share = nullptr);

}  // namespace dg
