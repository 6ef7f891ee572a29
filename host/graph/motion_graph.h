// The motion graph (paper Sec. IV): frames of all clips are nodes; each frame leads to the next
// one of its clip, and candidate transitions join similar poses (Eq. 9) with a cubic transition
// motion (Eq. 10) whose duration keeps every link's angular velocity within the data's maximum.
// Pruned to the largest strongly connected component: no dead ends, no endless loops.
// The stages live in descriptors, candidates, transitions and components; the file in graph_file.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/graph/graph_params.h"
#include "host/graph/transitions.h"
#include "host/motion/library.h"
#include "host/util/progress.h"

namespace dg {

class TileShare;  // host/graph/candidates.h

struct GraphStats {
  int64_t frames = 0, candidates = 0, too_fast = 0, stance_mismatch = 0, kept = 0, component_frames = 0, dropped_frames = 0,
          dropped_transitions = 0;
  double best_similarity = 0;  // the most similar eligible pair, whether or not above threshold
  double seconds_similarity = 0, seconds_transitions = 0, seconds_prune = 0, gflops = 0;
  std::string backend;
  std::vector<int64_t> tiles_per_rank;  // the similarity tiles each MPI rank computed (one entry alone)
  double rank_imbalance = 1;            // the busiest rank's work over the mean (a diagonal tile counts half)
  // The fused device path: the device's own time on the tiles (its timestamps), the host's time
  // waiting for it and merging their candidates (overlapped with the device's next tile).
  bool fused = false;
  double seconds_device = 0, seconds_waiting = 0, seconds_merging = 0;
  bool worker = false;  // an MPI rank other than 0: it computed its tiles and has no graph
};

struct MotionGraph {
  MotionLibrary library;
  GraphParams params;
  MotionParams motion_params;
  TransitionLimits limits;                 // the data's maxima that transitions keep within
  std::vector<Transition> transitions;     // sorted by (from, to)
  std::vector<uint32_t> out_begin;         // CSR over transitions by source frame (frames + 1)
  std::vector<uint8_t> in_component;       // per frame
  GraphStats stats;
  // Next frame in the same clip, if it stays in the component; -1 otherwise.
  int64_t next_in_clip(int64_t f) const;
  std::pair<const Transition*, const Transition*> out(int64_t f) const {
    return {transitions.data() + out_begin[f], transitions.data() + out_begin[f + 1]};
  }
};

// Throws dg::Error(Input) when no transition survives (saying which threshold would give some).
// With a share of several MPI ranks, every rank computes its tiles and rank 0 builds the graph;
// the others return a graph marked `worker` with nothing in it.
MotionGraph build_motion_graph(MotionLibrary library, const GraphParams& params, const MotionParams& motion_params,
                               compute::Backend& backend, const ProgressFn& progress = {}, TileShare* share = nullptr);

// Throws dg::Error(Input) when no clip of the library has a keyframe (a still figure).
void require_keyframes(const MotionLibrary& lib, const MotionParams& mp);

// Keeps the transitions inside the largest strongly connected component and indexes them.
void prune_to_component(MotionGraph& g);

}  // namespace dg
