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
#include "host/util/block_store.h"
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
  double reuse_weight = 1.5;    // beat-score units per replayed frame, over a window
  double reuse_half_life = 30;  // s
  // Mood (Sec. III): the song's loudness and onset density map to a target percentile of the
  // library's motion energy, between energy_calm and energy_lively; within the song the target
  // rises passage_gain per standard deviation of the momentary loudness. The mood term costs a
  // path its mean distance from that target (percentiles mapped to [-1, 1]); Eq. 12 multiplies
  // the same target by MC_intensity on the same scale (frames below energy_calm count as
  // energy_calm there: calm is slow motion, not standing).
  double mood_quiet_lufs = -30;    // LUFS: the calmest mood at or below this
  double mood_loud_lufs = -10;     // LUFS: the liveliest at or above this
  double mood_sparse_onsets = 2;   // onsets per second
  double mood_dense_onsets = 8;
  double mood_density_share = 0.25;  // the rest is loudness
  double energy_calm = 0.3;        // target percentile of the calmest mood
  double energy_lively = 0.8;      // and of the liveliest
  double passage_gain = 0.27;      // target percentile per standard deviation of momentary loudness
  double passage_min_db = 1.5;     // dB: the least standard deviation passages are measured in
  double passage_smooth = 0.5;     // s
  double mood_weight = 1.5;        // mood-term cost in units of the step's best beat score
  // Feet: among BP, a path's Eq. 12 match loses skate_weight per frame and h/s that its feet
  // skate on the floor where the footplant cleanup cannot hold them (MotionClip::foot_skate; on a
  // transition, measured on the poses Eq. 10 gives it). After BP, so the beat alignment stays.
  double skate_weight = 1;
  // Beat snapping (host/synth/beat_snap.h): the chosen keyframes within beat_snap of a beat are
  // moved onto it by a time warp whose playback speed stays within 1/(1+r) .. 1+r.
  double beat_snap = 0.2;          // s (0: off)
  double beat_snap_rate = 0.2;
  // The dance's frames (536 B each) stay in memory up to this many seconds of them; a longer
  // dance keeps them in a temporary file with that many in memory (frame_store.h).
  double hold_frames_s = 1200;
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
  bool every_path_replays = false;  // each path replays a frame inside the reuse window
  double best_beat = 0, chosen_beat = 0, chosen_intensity = 0;
  int committed = 0;
};


// A value per output frame, in a BlockStore with the dance's frames' limits (--hold-frames-s):
// past them it goes to a file as the frames do, so a long dance's curves are not held whole.
using FrameCurve = BlockStore<float>;

struct Choreography {
  double fps = 30;
  BlockStore<PlayItem> items;        // one per output frame, exactly as many as the song needs
  std::vector<SynthStep> steps;      // one per synthesis step: the segment list's scale
  FrameCurve asc_beat, asc_intensity;  // music features on the output grid
  FrameCurve mc_stop, mc_intensity;    // motion features along the result
  // Eq. 12's two sides on its shared scale [-1, 1]: the song's energy target (mood level plus
  // passages) and the library percentile of MC_intensity along the result.
  FrameCurve energy_target, mc_intensity_scaled;
  double mood = 0;                   // the song's mood in [0, 1] (0 calmest)
  std::vector<std::string> warnings;
  bool any_truncated = false;
  double seconds = 0;
};

Choreography synthesize(const MotionGraph& graph, const MusicFeatures& music, const SynthParams& params,
                        compute::Backend& backend);


// Features of transition `t` at steps 1..T-1 (blended from both ends; the skate measured on the
// transition's own poses, as the dance plays them).
struct TransitionFeatures {
  std::vector<float> stop, intensity, energy;  // MC_stop, MC_intensity, motion energy (raw)
  std::vector<float> skate;                    // h/s, as MotionClip::foot_skate
};
TransitionFeatures transition_features(const MotionGraph& g, int32_t index);

}  // namespace dg
