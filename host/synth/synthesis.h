// Dance synthesis (paper Sec. V): from the current frame, enumerate the motion-graph paths that
// fill the next window T, score them on the compute backend by MatchEval_beat (Eq. 11), keep the
// best few (BP), choose among them by the intensity correlation (Eq. 12), commit, repeat.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/graph/motion_graph.h"
#include "host/music/analysis.h"
#include "host/util/params.h"

namespace dg {

struct SynthParams {
  double window = 3.0;        // s: the search range T
  int top_k = 5;              // size of BP
  int seed = 1;
  int max_paths = 16384;      // enumeration bound per step
  int max_transitions = 2;    // transitions per path within one window
  double min_segment = 0.4;   // s of clip motion between two transitions on a path
  double advance = 0.5;       // fraction of the window committed per step
  bool rhythm_only = false;   // ignore intensity (the paper's Fig. 8 comparison)
  bool random_walk = false;   // choose a random path (baseline)
  int start = -1;             // global start frame; -1: chosen from the seed
  // Variety: a library frame played within reuse_window is refused unless every path replays
  // one; older plays cost reuse_weight per frame played once, their count halving every
  // reuse_half_life.
  double reuse_window = 10;     // s
  double reuse_weight = 0.5;    // beat-score units per replayed frame, over a window
  double reuse_half_life = 30;  // s
  static const std::vector<ParamDecl<SynthParams>>& params();
  static const std::vector<ParamRule>& param_rules();
};

// One output frame: a clip frame, or step k (1..T-1) of a transition.
struct PlayItem {
  int64_t frame = -1;      // global clip frame, or -1 inside a transition
  int32_t transition = -1; // index into MotionGraph::transitions
  int32_t step = 0;
};

struct SynthStep {
  int64_t out_frame = 0;   // first output frame the step planned
  int paths = 0;
  bool truncated = false;  // the enumeration bound cut paths
  double best_beat = 0, chosen_beat = 0, chosen_intensity = 0;
  int committed = 0;
};


struct Choreography {
  double fps = 30;
  std::vector<PlayItem> items;       // one per output frame, exactly as many as the song needs
  std::vector<SynthStep> steps;
  std::vector<float> asc_beat, asc_intensity;           // music features on the output grid
  std::vector<float> mc_stop, mc_intensity;             // motion features along the result
  std::vector<float> asc_intensity_z, mc_intensity_z;   // normalised as scored
  std::vector<std::string> warnings;
  bool any_truncated = false;
  double seconds = 0;
};

Choreography synthesize(const MotionGraph& graph, const MusicFeatures& music, const SynthParams& params,
                        compute::Backend& backend);


// Features of transition `t` at steps 1..T-1 (blended from both ends).
void transition_features(const MotionGraph& g, const Transition& t, std::vector<float>& stop, std::vector<float>& inten);

}  // namespace dg
