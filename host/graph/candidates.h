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
  int64_t frames() const { return static_cast<int64_t>(filled_.size()); }
  int64_t count() const;                    // candidates kept, over all rows
  // Row f's best min(k, kept) candidates into out, best first (the total order); returns how many.
  // The row's slots are left sorted, worst first (a second call only reads them; a full row stays
  // a heap).
  int best(int64_t f, int k, Transition* out);
  std::vector<Transition> collect() const;  // by source frame
  std::vector<Transition> take();           // the same, and the slots freed
  // Rows [begin, end) as bytes, for another process's insert_packed, into out (resized; its memory
  // reused): the first row and the row count (4 bytes each), each row's count (2 bytes), then the
  // rows' slots (8 bytes a candidate, half a transition).
  void pack_rows(int64_t begin, int64_t end, std::vector<uint8_t>& out) const;
  // Inserts the candidates of a pack_rows() of a top-k of as many frames; returns the bytes it read.
  size_t insert_packed(const uint8_t* bytes, size_t size);

 private:
  // A kept candidate: its row is its source frame, and a candidate has no duration yet (8 bytes,
  // not a Transition's 16: a million frames keep 24 each).
  struct Slot {
    uint32_t to;
    float similarity;
  };
  void sift_down(Slot* row, Slot s) const;
  int keep_;
  std::vector<Slot> slots_;  // k a row; a full row is a heap, its worst first
  std::vector<uint16_t> filled_;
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
// The same, 8 columns at a time with AVX2 (only where the build targets it; used where AVX-512 is not).
float prefilter_row_avx2(const RowScan& s, std::vector<int64_t>& marked);
bool have_avx2_prefilter();

// A build spread over processes (MPI ranks: host/dist): the upper-triangle tiles, numbered in
// row-major order, go to the ranks in turn (tile t to rank t mod R), and the per-row candidates of
// every rank meet in rank 0, which merges them under the same total order, so the kept set is the
// one-process build's. Dealing tiles (not tile rows) keeps the work even when there are few tile
// rows per rank: at 100k frames and 64 ranks, rows dealt in turn would leave the busiest rank
// 1.75x the mean (1.30 dealt back and forth); tiles leave it 1.006x.
class TileShare {
 public:
  virtual ~TileShare() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // A rank other than 0: sends bytes to rank 0, and returns once they may be reused.
  virtual void send_to_root(const std::vector<uint8_t>& bytes) = 0;
  // Rank 0: the next bytes that rank `from` sent, into bytes (resized; its memory reused).
  virtual void receive_from(int from, std::vector<uint8_t>& bytes) = 0;
  virtual double max_all(double v) = 0;  // over every rank, on every rank
  virtual double sum_all(double v) = 0;
  virtual bool same_on_all(uint64_t v) = 0;  // every rank gave the same v (the answer on every rank)
};

// How the tiles of `frames` frames in tiles of side `tile` fall to `ranks` ranks: tiles per rank, and
// work per rank (a diagonal tile counts half: only its upper half is scanned), with the imbalance
// (the busiest rank's work over the mean).
struct TileSplit {
  int64_t tile_rows = 0;
  std::vector<int64_t> tiles;
  std::vector<double> work;
  double imbalance = 1;
};
TileSplit split_tiles(int64_t frames, int64_t tile, int ranks);

// The pass visits its tiles a band of this many tile rows at a time, column by column within the
// band, so that the band's row blocks of descriptors and the column in hand are all it needs at
// once: it holds those (about 21 MB at the CPU's tile side) and computes each column block once
// per band. At a million frames that is about 11 times the library's descriptors in all, a few
// tenths of a second against minutes of products, where holding them all took 408 MB.
constexpr int64_t kDescriptorBandRows = 64;
constexpr int64_t kDescriptorBlocksHeld = kDescriptorBandRows + 8;  // the band's row blocks and the columns in hand

struct CandidateStats {
  double flops = 0;
  double best_similarity = -1e30;  // the most similar eligible pair, above threshold or not
  TileSplit split;  // how the tiles fell to the ranks (one rank alone)
  // The fused device path (the backend's tile_maxima): how long the host waited for the device
  // and how long it spent merging candidates, overlapped with the device's next tile.
  bool fused = false;
  double seconds_waiting = 0, seconds_merging = 0;
  int64_t descriptor_blocks_computed = 0;  // tile blocks of descriptors computed (one per tile row, if each once)
};
// The candidates of the whole library, each frame's in its row. `progress` hears "similarity".
// With a share of more than one rank, only rank 0's rows hold them (the others have no rows).
RowTopK similarity_candidate_rows(const MotionLibrary& lib, const GraphParams& params, double fps,
                                  compute::Backend& backend, const ProgressFn& progress = {},
                                  CandidateStats* stats = nullptr, TileShare* share = nullptr);
// The same as one list, by source frame (rank 0's; the other ranks return none).
std::vector<Transition> similarity_candidates(const MotionLibrary& lib, const GraphParams& params, double fps,
                                              compute::Backend& backend, const ProgressFn& progress = {},
                                              CandidateStats* stats = nullptr, TileShare* share = nullptr);

}  // namespace dg
