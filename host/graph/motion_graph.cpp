#include "host/graph/motion_graph.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "host/util/error.h"
#include "host/graph/candidates.h"
#include "host/graph/components.h"
#include "host/util/interrupt.h"
#include "host/util/stopwatch.h"

namespace dg {

const std::vector<ParamDecl<GraphParams>>& GraphParams::params() {
  static const std::vector<ParamDecl<GraphParams>> table = {
      {"alpha", "s^2", 0.0, 10.0, &GraphParams::alpha, "weight of the link-velocity term of Eq. 9"},
      {"threshold", "", -100.0, 1000.0, &GraphParams::threshold, "Eq. 9 similarity a transition must reach (pose term <= 17)"},
      {"min-gap", "s", 0.0, 60.0, &GraphParams::min_gap, "pairs closer than this within one clip are not transitions"},
      {"max-out", "", 1, 64, &GraphParams::max_out, "transitions kept per source frame"},
      {"max-transition", "s", 0.05, 10.0, &GraphParams::max_transition, "longest transition motion"},
      {"min-transition", "s", 0.0, 5.0, &GraphParams::min_transition, "shortest transition motion"},
      {"omega-percentile", "%", 50.0, 100.0, &GraphParams::omega_percentile, "percentile of link angular speed taken as the maximum"},
      {"stance-tolerance", "h", 0.0, 10.0, &GraphParams::stance_tolerance,
       "where both feet are planted at both ends of a transition, the vector between them may differ by at most this (else the feet would skate past each other)"},
      {"tile", "frames", 64, 8192, &GraphParams::tile, "similarity tile side (0: the backend's, 768 on the CPU, 1024 on Vulkan)", {}, kZeroAllowed},
      {"candidate-factor", "", 1, 64, &GraphParams::candidate_factor, "candidates each frame keeps in the similarity pass, as a multiple of max-out (room for the infeasible)"},
  };
  return table;
}

const std::vector<ParamRule>& GraphParams::param_rules() {
  static const std::vector<ParamRule> rules = {{"min-transition", "max-transition", ParamRule::AtMost}};
  return rules;
}

int64_t MotionGraph::next_in_clip(int64_t f) const {
  auto [c, i] = library.locate(f);
  if (i + 1 >= static_cast<int>(library.clips[c].size())) return -1;
  return in_component[f + 1] ? f + 1 : -1;
}

void prune_to_component(MotionGraph& g) {
  const int64_t n = g.library.frames();
  g.out_begin = index_by_source(n, g.transitions);
  g.in_component = largest_component(n, g.library.clip_of_frames(), g.transitions, g.out_begin);
  // In place: a copy of the kept ones beside them was a third of a million-frame build's peak.
  const size_t before = g.transitions.size();
  std::erase_if(g.transitions, [&g](const Transition& t) { return !g.in_component[t.from] || !g.in_component[t.to]; });
  g.stats.dropped_transitions = static_cast<int64_t>(before - g.transitions.size());
  g.out_begin = index_by_source(n, g.transitions);
  g.stats.component_frames = std::count(g.in_component.begin(), g.in_component.end(), 1);
  g.stats.dropped_frames = n - g.stats.component_frames;
  g.stats.kept = static_cast<int64_t>(g.transitions.size());
}

void require_keyframes(const MotionLibrary& lib, const MotionParams& mp) {
  for (auto& c : lib.clips)
    if (!c.keyframes[0].empty() || !c.keyframes[1].empty()) return;
  throw input_error("the motion library has no keyframes: in none of its " + std::to_string(lib.clips.size()) +
                    " clips does a hand move and stop (a figure that only stands, a T-pose?). A keyframe needs a hand "
                    "moving faster than stop-peak-floor (" + format_number(mp.stop_peak_floor) +
                    " h/s) that slows by stop-prominence (" + format_number(mp.stop_prominence) +
                    " h/s) and moves on; the dance has nothing to put on the beats");
}

namespace {

// What the MPI ranks must agree on before they share the tiles: the clips (name, frames and a sum
// of every joint coordinate), the options that shape the pass and the tile side. Ranks that read
// different files, or ran with other options or other tile sides, would otherwise merge
// candidates of different libraries or deal the tiles differently, without a word.
uint64_t pass_fingerprint(const MotionLibrary& lib, const GraphParams& p, int tile_side, double fps) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&h](const void* data, size_t bytes) {
    for (size_t i = 0; i < bytes; ++i) h = (h ^ static_cast<const unsigned char*>(data)[i]) * 1099511628211ull;
  };
  auto mix_value = [&mix](auto v) { mix(&v, sizeof v); };
  for (const MotionClip& c : lib.clips) {
    mix(c.name.data(), c.name.size());
    mix_value(uint64_t(c.size()));
    double sum = 0;
    for (const Pose& pose : c.poses)
      for (const glm::dvec3& j : pose) sum += j.x + j.y + j.z;
    mix_value(sum);
  }
  for (double v : {p.alpha, p.threshold, p.min_gap, p.max_transition, p.min_transition, p.omega_percentile,
                   p.stance_tolerance, fps})
    mix_value(v);
  for (int v : {p.max_out, p.candidate_factor, tile_side}) mix_value(v);
  return h;
}

}  // namespace

MotionGraph build_motion_graph(MotionLibrary library, const GraphParams& p, const MotionParams& mp,
                               compute::Backend& backend, const ProgressFn& progress, TileShare* share) {
  MotionGraph g;
  g.library = std::move(library);
  g.library.index();
  g.params = p;
  g.motion_params = mp;
  const int64_t n = g.library.frames();
  g.stats.frames = n;
  g.stats.backend = backend.name();
  if (n < 2) throw input_error("the motion library has fewer than two frames");
  require_keyframes(g.library, mp);
  validate_params("motion graph", p);
  g.limits = transition_limits(g.library, p.omega_percentile);

  if (share && share->size() > 1 && !share->same_on_all(pass_fingerprint(g.library, p, p.tile_side(backend.traits()), mp.fps)))
    throw input_error(
        "the MPI ranks would not build the same graph: their motion libraries (clips, frames or poses), options or tile "
        "sides differ. Every rank must read the same files with the same options (with mixed backends, give --tile)");
  Stopwatch watch;
  CandidateStats cs;
  RowTopK candidates = similarity_candidate_rows(g.library, p, mp.fps, backend, progress, &cs, share);
  g.stats.seconds_similarity = watch.lap();
  g.stats.tiles_per_rank = cs.split.tiles;
  g.stats.fused = cs.fused;
  g.stats.seconds_waiting = cs.seconds_waiting;
  g.stats.seconds_merging = cs.seconds_merging;
  for (const auto& t : backend.timings())
    if (t.kernel == "tile_maxima") g.stats.seconds_device += t.seconds;
  g.stats.rank_imbalance = cs.split.imbalance;
  if (share && share->size() > 1 && share->rank() != 0) {
    g.stats.worker = true;
    return g;
  }
  g.stats.gflops = cs.flops / std::max(1e-9, g.stats.seconds_similarity) * 1e-9;
  g.stats.best_similarity = cs.best_similarity;
  const double best_sim = cs.best_similarity;
  g.stats.candidates = candidates.count();
  if (g.stats.candidates == 0)
    throw input_error("no pair of frames reaches the similarity threshold " + format_number(p.threshold) +
                      " (the most similar pair scores " + format_number(best_sim) + "; try --threshold " +
                      format_number(std::floor(best_sim * 0.98 * 100) / 100) + ")");

  // Transition durations (Eq. 10 and the angular-speed limit).
  const int tmin = std::max(2, static_cast<int>(std::lround(p.min_transition * mp.fps)));
  const int tmax = std::max(tmin, static_cast<int>(std::lround(p.max_transition * mp.fps)));
  g.transitions = feasible_transitions(g.library, candidates, g.limits, p.stance_tolerance, p.max_out, tmin, tmax,
                                       &g.stats.too_fast, &g.stats.stance_mismatch);
  candidates = RowTopK(0, 1);  // its slots (192 bytes a frame) go before the pruning's arrays
  g.stats.seconds_transitions = watch.lap();
  throw_if_interrupted();

  prune_to_component(g);
  g.stats.seconds_prune = watch.lap();
  if (g.stats.component_frames < 2)
    throw input_error("the motion graph has no strongly connected part: the transitions found (" +
                      std::to_string(g.stats.candidates) + ") never lead back; try a lower --threshold than " +
                      format_number(p.threshold));
  return g;
}

}  // namespace dg
