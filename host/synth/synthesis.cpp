#include "host/synth/synthesis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "host/util/error.h"
#include "host/util/stopwatch.h"

namespace dg {

const std::vector<ParamDecl<SynthParams>>& SynthParams::params() {
  static const std::vector<ParamDecl<SynthParams>> table = {
      {"window", "s", 0.5, 20.0, &SynthParams::window, "search range T of Eq. 11-12"},
      {"top-k", "", 1, 1000, &SynthParams::top_k, "paths kept by beat score (BP) before the intensity choice"},
      {"seed", "", 0, 2147483647, &SynthParams::seed, "random seed (start frame, sampling, random walk)"},
      {"max-paths", "", 16, 1000000, &SynthParams::max_paths, "paths enumerated per step (beyond this they are sampled)"},
      {"max-transitions", "", 0, 8, &SynthParams::max_transitions, "transitions per path within one window"},
      {"min-segment", "s", 0.0, 10.0, &SynthParams::min_segment, "clip motion between two transitions of a path"},
      {"advance", "", 0.05, 1.0, &SynthParams::advance, "fraction of the window committed per step"},
      {"start", "frame", -1, 2147483647, &SynthParams::start, "global start frame of the library (-1: from the seed)"},
      {"reuse-window", "s", 0.0, 600.0, &SynthParams::reuse_window,
       "no library frame is played twice within this, unless every path does (0: off)"},
      {"reuse-weight", "", 0.0, 100.0, &SynthParams::reuse_weight,
       "beat-score cost of a path that replays its whole window once (older plays; 0: off)"},
      {"reuse-half-life", "s", 1.0, 3600.0, &SynthParams::reuse_half_life,
       "how fast the memory of a played frame fades"},
      {"rhythm-only", "", 0, 0, &SynthParams::rhythm_only, "ignore intensity: choose by the beat score alone (the paper's Fig. 8 comparison)"},
      {"random-walk", "", 0, 0, &SynthParams::random_walk, "walk the same graph at random (baseline)"},
  };
  return table;
}

const std::vector<ParamRule>& SynthParams::param_rules() {
  static const std::vector<ParamRule> rules = {{"rhythm-only", "random-walk", ParamRule::Exclusive}};
  return rules;
}

namespace {

struct PathItem {
  int64_t start = 0;   // clip run: first global frame; transition: index
  int32_t len = 0;     // frames this item plays
  bool transition = false;
};

struct Partial {
  std::vector<PathItem> items;
  int64_t last = 0;    // last clip frame played
  int length = 0;      // frames played
  int transitions = 0;
  int since = 0;       // clip frames since the last transition
};

double mean_of(const std::vector<float>& v) {
  return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}
double sd_of(const std::vector<float>& v, double m) {
  double s = 0;
  for (float x : v) s += (x - m) * (x - m);
  return v.empty() ? 1 : std::sqrt(s / v.size());
}

}  // namespace

void transition_features(const MotionGraph& g, const Transition& t, std::vector<float>& stop, std::vector<float>& inten) {
  auto [ca, fa] = g.library.locate(t.from);
  auto [cb, fb] = g.library.locate(t.to);
  const MotionClip& A = g.library.clips[ca];
  const MotionClip& B = g.library.clips[cb];
  stop.resize(t.duration - 1);
  inten.resize(t.duration - 1);
  for (int k = 1; k < t.duration; ++k) {
    const double w = double(k) / t.duration;
    const int ia = std::min<int>(A.size() - 1, fa + k);
    const int ib = std::max(0, fb - t.duration + k);
    stop[k - 1] = static_cast<float>((1 - w) * A.mc_stop[ia] + w * B.mc_stop[ib]);
    inten[k - 1] = static_cast<float>((1 - w) * A.mc_intensity[ia] + w * B.mc_intensity[ib]);
  }
}

namespace {

// The feature timeline the path scorer reads: MC_stop and MC_intensity (z-scored over the
// component) of every library frame, then, per step, the transitions that step's paths use.
// Transition features are computed once and cached raw.
class FeatureTimeline {
 public:
  explicit FeatureTimeline(const MotionGraph& g) : g_(g), library_frames_(g.library.frames()) {
    stop.resize(library_frames_);
    intensity.resize(library_frames_);
    reuse.assign(library_frames_, 0.0f);
    const MotionLibrary& lib = g.library;
    for (size_t c = 0; c < lib.clips.size(); ++c)
      for (size_t f = 0; f < lib.clips[c].size(); ++f) {
        stop[lib.offset[c] + f] = static_cast<float>(lib.clips[c].mc_stop[f]);
        intensity[lib.offset[c] + f] = static_cast<float>(lib.clips[c].mc_intensity[f]);
      }
    // Normalise intensities (z-scores) so that Eq. 12 is a correlation whatever the units.
    std::vector<float> comp;
    for (int64_t f = 0; f < library_frames_; ++f)
      if (g.in_component[f]) comp.push_back(intensity[f]);
    mean_ = mean_of(comp);
    sd_ = std::max(1e-9, sd_of(comp, mean_));
    for (auto& v : intensity) v = static_cast<float>((v - mean_) / sd_);
  }
  // Back to the library frames alone, for the next step's transitions.
  void begin_step() {
    stop.resize(library_frames_);
    intensity.resize(library_frames_);
    reuse.resize(library_frames_);
    step_offset_.clear();
  }
  // The timeline offset of transition t's steps, appending them on first use in this step.
  int32_t transition_offset(int32_t t) {
    if (auto found = step_offset_.find(t); found != step_offset_.end()) return found->second;
    const auto& cached = transition(t);
    const int32_t off = static_cast<int32_t>(stop.size());
    stop.insert(stop.end(), cached.first.begin(), cached.first.end());
    for (float v : cached.second) intensity.push_back(static_cast<float>(v));
    reuse.resize(stop.size(), 0.0f);  // transition frames are new motion
    step_offset_[t] = off;
    return off;
  }
  // Appended transition intensities are raw; normalise them like the clip frames.
  void finish_step() {
    for (size_t i = library_frames_; i < intensity.size(); ++i)
      intensity[i] = static_cast<float>((intensity[i] - mean_) / sd_);
  }
  // (MC_stop, raw MC_intensity) at steps 1..T-1 of transition t.
  const std::pair<std::vector<float>, std::vector<float>>& transition(int32_t t) {
    auto& cached = cache_[t];
    if (cached.first.empty()) transition_features(g_, g_.transitions[t], cached.first, cached.second);
    return cached;
  }
  double z(double raw) const { return (raw - mean_) / sd_; }

  std::vector<float> stop, intensity;
  std::vector<float> reuse;  // the replay penalty of each entry (ReplayMemory writes the library's)

 private:
  const MotionGraph& g_;
  int64_t library_frames_;
  double mean_ = 0, sd_ = 1;
  std::map<int32_t, std::pair<std::vector<float>, std::vector<float>>> cache_;
  std::map<int32_t, int32_t> step_offset_;
};

// How recently and how often each library frame was played (motion-graph practice: a use count
// that decays), as a penalty per frame for the path scorer. Only frames played lately are
// tracked, so a step costs what the dance played, not the library's size.
class ReplayMemory {
 public:
  static constexpr float kRecent = 1e4f;  // per frame: a replay inside the reuse window
  ReplayMemory(int64_t frames, double fps, const SynthParams& p)
      : last_(frames, -1), count_(frames, 0.0f), counted_at_(frames, 0), recent_(static_cast<int64_t>(std::lround(p.reuse_window * fps))),
        decay_per_frame_(std::log(2.0) / (p.reuse_half_life * fps)), weight_(p.reuse_weight), on_(p.reuse_window > 0 || p.reuse_weight > 0) {}
  void played(int64_t frame, int64_t at) {
    if (!on_) return;
    if (last_[frame] < 0 && count_[frame] == 0) touched_.push_back(frame);
    count_[frame] = decayed(frame, at) + 1.0f;
    counted_at_[frame] = at;
    last_[frame] = at;
  }
  // The penalty of each tracked frame for a window of W frames starting at output frame `now`.
  void write_penalties(int64_t now, int W, std::vector<float>& penalty) {
    size_t keep = 0;
    for (size_t i = 0; i < touched_.size(); ++i) {
      const int64_t f = touched_[i];
      const float c = decayed(f, now);
      const bool recent = recent_ > 0 && now - last_[f] < recent_;
      penalty[f] = recent ? kRecent : weight_ * c / static_cast<float>(W);
      if (recent || c > 1e-3f) touched_[keep++] = f;
      else penalty[f] = 0.0f, count_[f] = 0.0f, last_[f] = -1;  // forgotten
    }
    touched_.resize(keep);
  }

 private:
  float decayed(int64_t f, int64_t now) const {
    return count_[f] * static_cast<float>(std::exp(-decay_per_frame_ * double(now - counted_at_[f])));
  }
  std::vector<int64_t> last_;
  std::vector<float> count_;
  std::vector<int64_t> counted_at_;
  std::vector<int64_t> touched_;
  int64_t recent_;
  double decay_per_frame_;
  float weight_;
  bool on_;
};

using Path = std::vector<PathItem>;

struct SynthContext {
  const MotionGraph& g;
  const MusicFeatures& music;
  const SynthParams& p;
  compute::Backend& backend;
  Choreography ch;
  FeatureTimeline timeline;
  std::mt19937_64 rng;
  ReplayMemory memory;
  int64_t total = 0;   // output frames
  int window = 0;      // W, frames
  int min_seg = 0;     // frames
  int64_t cur = 0;     // last committed clip frame
  int since = 1 << 20; // clip frames committed since the last transition
};

// The output grid, the music features on it, the warnings, and the start frame.
void initialize_context(SynthContext& c) {
  Choreography& ch = c.ch;
  const SynthParams& p = c.p;
  validate_params("synthesis", p);
  ch.fps = c.g.motion_params.fps;
  const double fps = ch.fps;
  c.total = std::max<int64_t>(1, std::llround(c.music.duration * fps));
  c.window = std::max(1, static_cast<int>(std::lround(p.window * fps)));
  c.min_seg = static_cast<int>(std::lround(p.min_segment * fps));
  if (c.music.duration < p.window)
    ch.warnings.push_back("the song (" + format_number(c.music.duration) + " s) is shorter than the window (" +
                          format_number(p.window) + " s): one window covers it");
  ch.asc_beat = c.music.beat_on_grid(fps, c.total);
  ch.asc_intensity = c.music.intensity_on_grid(fps, c.total);
  if (c.music.beats.empty()) ch.warnings.push_back("the music has no beats: the dance follows intensity alone");
  ch.asc_intensity_z = ch.asc_intensity;
  const double mm = mean_of(ch.asc_intensity), ss = std::max(1e-9, sd_of(ch.asc_intensity, mm));
  for (auto& v : ch.asc_intensity_z) v = static_cast<float>((v - mm) / ss);

  const int64_t N = c.g.library.frames();
  std::vector<int64_t> comp_frames;
  for (int64_t f = 0; f < N; ++f)
    if (c.g.in_component[f]) comp_frames.push_back(f);
  if (static_cast<int64_t>(comp_frames.size()) < c.total)
    ch.warnings.push_back("the motion graph (" + format_number(comp_frames.size() / fps) +
                          " s of motion) is shorter than the song (" + format_number(c.music.duration) +
                          " s): the dance loops through it");
  if (p.start >= 0) {
    if (p.start >= N || !c.g.in_component[p.start])
      throw usage_error("synthesis parameter start = " + std::to_string(p.start) + " is not a frame of the motion graph's component (0.." +
                        std::to_string(N - 1) + ")");
    c.cur = p.start;
  } else {
    c.cur = comp_frames[std::uniform_int_distribution<size_t>(0, comp_frames.size() - 1)(c.rng)];
  }
  ch.items.push_back({c.cur, -1, 0});
  c.memory.played(c.cur, 0);
}

struct Enumeration {
  std::vector<Path> paths;
  bool truncated = false;  // the bound cut paths
};

// The paths that extend `P` at this level: walk along the clip from P.last and, at each frame,
// optionally leave by a transition. Complete paths go to `done`, shorter ones to `next`.
void extend_partial(const SynthContext& c, const Partial& P, int level, int Weff, std::vector<Path>& done,
                    std::vector<Partial>& next) {
  const MotionGraph& g = c.g;
  int64_t u = P.last;
  int played = 0;  // clip frames after P.last
  while (true) {
    const int len_here = P.length + played;
    // Leaving early is allowed where the clip ends (a dead end) and nothing else leads on.
    const bool dead_end = g.next_in_clip(u) < 0;
    if (level < c.p.max_transitions && (P.since + played >= c.min_seg || dead_end) && len_here < Weff) {
      auto [tb, te] = g.out(u);
      for (const Transition* t = tb; t != te; ++t) {
        Partial Q;
        Q.items = P.items;
        if (played > 0) Q.items.push_back({P.last + 1, played, false});
        const int32_t ti = static_cast<int32_t>(t - g.transitions.data());
        Q.items.push_back({ti, t->duration - 1, true});
        Q.items.push_back({t->to, 1, false});
        Q.length = len_here + t->duration;
        Q.last = t->to;
        Q.transitions = P.transitions + 1;
        Q.since = 1;
        if (Q.length >= Weff) done.push_back(std::move(Q.items));
        else next.push_back(std::move(Q));
      }
    }
    if (len_here >= Weff) {
      Path items = P.items;
      if (played > 0) items.push_back({P.last + 1, played, false});
      done.push_back(std::move(items));
      return;
    }
    const int64_t nx = g.next_in_clip(u);
    if (nx < 0) return;  // dead end: only transitions lead on
    u = nx;
    ++played;
  }
}

// The bound: keep `budget` of a level's paths, sampled deterministically from the seed.
void sample_level(std::mt19937_64& rng, size_t budget, std::vector<Path>& done, std::vector<Partial>& next) {
  const size_t produced = done.size() + next.size();
  std::vector<size_t> idx(produced);
  std::iota(idx.begin(), idx.end(), 0);
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(budget);
  std::sort(idx.begin(), idx.end());
  std::vector<Path> d2;
  std::vector<Partial> n2;
  for (size_t i : idx) {
    if (i < done.size()) d2.push_back(std::move(done[i]));
    else n2.push_back(std::move(next[i - done.size()]));
  }
  done.swap(d2);
  next.swap(n2);
}

// Every path that fills the window from the current frame, level by level (by number of
// transitions), within the max-paths bound.
Enumeration enumerate_paths(SynthContext& c, int Weff) {
  Enumeration e;
  std::vector<Partial> frontier(1);
  frontier[0].last = c.cur;
  frontier[0].since = c.since;
  size_t budget = static_cast<size_t>(c.p.max_paths);
  for (int level = 0; level <= c.p.max_transitions && !frontier.empty(); ++level) {
    std::vector<Partial> next;
    std::vector<Path> done_here;
    for (const Partial& P : frontier) extend_partial(c, P, level, Weff, done_here, next);
    if (done_here.size() + next.size() > budget) {
      e.truncated = true;
      sample_level(c.rng, budget, done_here, next);
    }
    budget -= std::min(budget, done_here.size());
    for (auto& d : done_here) e.paths.push_back(std::move(d));
    frontier.swap(next);
    if (budget == 0) {
      e.truncated = e.truncated || !frontier.empty();
      break;
    }
  }
  return e;
}

// When no path fills the window within the bounds: continue along the clip, else take the
// first transition; the component guarantees a way on.
Path greedy_path(const MotionGraph& g, int64_t from, int Weff) {
  Path items;
  int64_t u = from;
  int len = 0;
  while (len < Weff) {
    const int64_t nx = g.next_in_clip(u);
    if (nx >= 0) {
      items.push_back({nx, 1, false});
      u = nx;
      ++len;
    } else {
      auto [tb, te] = g.out(u);
      if (tb == te) throw input_error("the motion graph has a dead end at frame " + std::to_string(u));
      items.push_back({static_cast<int64_t>(tb - g.transitions.data()), tb->duration - 1, true});
      items.push_back({tb->to, 1, false});
      u = tb->to;
      len += tb->duration;
    }
  }
  return items;
}

struct PathScores {
  std::vector<float> beat, intensity, reuse;
};

// Packs the paths as segments of the feature timeline and scores them in one batch on the
// backend (Eq. 11 and the Eq. 12 sum).
PathScores score_paths(SynthContext& c, const std::vector<Path>& paths, int64_t pos, int Weff) {
  const int n = static_cast<int>(paths.size());
  int max_seg = 1;
  for (auto& path : paths) max_seg = std::max<int>(max_seg, path.size());
  FeatureTimeline& tl = c.timeline;
  tl.begin_step();
  c.memory.write_penalties(pos, Weff, tl.reuse);
  std::vector<int32_t> seg_off(static_cast<size_t>(n) * max_seg, 0), seg_len(seg_off.size(), 0);
  for (int pi = 0; pi < n; ++pi)
    for (size_t j = 0; j < paths[pi].size(); ++j) {
      const PathItem& it = paths[pi][j];
      const size_t at = static_cast<size_t>(pi) * max_seg + j;
      seg_off[at] = it.transition ? tl.transition_offset(static_cast<int32_t>(it.start)) : static_cast<int32_t>(it.start);
      seg_len[at] = it.len;
    }
  tl.finish_step();
  std::vector<float> mbeat(Weff), minten(Weff);
  for (int k = 0; k < Weff; ++k) {
    mbeat[k] = c.ch.asc_beat[pos + k];
    minten[k] = c.ch.asc_intensity_z[pos + k];
  }
  PathScores s{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)};
  compute::PathScoreInput in{tl.stop, tl.intensity, seg_off, seg_len, n, max_seg, Weff, mbeat, minten, tl.reuse};
  compute::PathScoreOutput out{s.beat, s.intensity, s.reuse};
  c.backend.path_score(in, out);
  return s;
}

// BP = the top-k paths by beat score less the replay penalty, among the paths that replay no
// frame inside the reuse window (all paths when every one does); among BP, the best intensity
// match. (Random walk: any path; no beats: intensity alone; rhythm only: the best score.)
int choose_path(SynthContext& c, const PathScores& s, SynthStep& st) {
  const int n = static_cast<int>(s.beat.size());
  bool any_fresh = false;
  for (int i = 0; i < n && !any_fresh; ++i) any_fresh = s.reuse[i] < ReplayMemory::kRecent;
  std::vector<int> order;
  for (int i = 0; i < n; ++i)
    if (!any_fresh || s.reuse[i] < ReplayMemory::kRecent) order.push_back(i);
  // When every path replays recent frames, the fewest replays win.
  auto key = [&](int i) { return s.beat[i] - s.reuse[i]; };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) > key(b); });
  int chosen = order[0];
  if (c.p.random_walk) {
    chosen = std::uniform_int_distribution<int>(0, n - 1)(c.rng);
  } else if (c.music.beats.empty()) {
    for (int i : order)
      if (s.intensity[i] - s.reuse[i] > s.intensity[chosen] - s.reuse[chosen]) chosen = i;
  } else if (!c.p.rhythm_only) {
    const int k = std::min<int>(c.p.top_k, static_cast<int>(order.size()));
    for (int i = 1; i < k; ++i)
      if (s.intensity[order[i]] > s.intensity[chosen]) chosen = order[i];
  }
  st.best_beat = s.beat[order[0]];
  st.chosen_beat = s.beat[chosen];
  st.chosen_intensity = s.intensity[chosen];
  return chosen;
}

// Commits the first `advance` of the window (never stopping inside a transition); returns the
// frames committed.
int commit_path(SynthContext& c, const Path& path, int Weff) {
  const int commit = std::max(1, static_cast<int>(std::lround(c.p.advance * Weff)));
  int committed = 0;
  bool after_transition = false;  // a transition's destination frame is always committed with it
  for (const PathItem& it : path) {
    if (committed >= commit && !it.transition && !after_transition) break;
    after_transition = it.transition;
    if (it.transition) {
      const Transition& t = c.g.transitions[it.start];
      for (int k = 1; k < t.duration; ++k) c.ch.items.push_back({-1, static_cast<int32_t>(it.start), k});
      committed += t.duration - 1;
      c.since = 0;
    } else {
      const int take = std::min(it.len, std::max(1, commit - committed));
      for (int k = 0; k < take; ++k) {
        c.memory.played(it.start + k, static_cast<int64_t>(c.ch.items.size()));
        c.ch.items.push_back({it.start + k, -1, 0});
      }
      committed += take;
      c.since += take;
      c.cur = it.start + take - 1;
      if (take < it.len) break;
    }
  }
  return committed;
}

// One step: enumerate, score, choose, commit.
void synthesis_step(SynthContext& c) {
  const int64_t pos = static_cast<int64_t>(c.ch.items.size());  // next output frame
  const int Weff = static_cast<int>(std::min<int64_t>(c.window, c.total - pos));
  Enumeration e = enumerate_paths(c, Weff);
  if (e.paths.empty()) {
    c.ch.warnings.push_back("step at " + format_number(pos / c.ch.fps) + " s: no path within the bounds; walked on greedily");
    e.paths.push_back(greedy_path(c.g, c.cur, Weff));
  }
  const PathScores scores = score_paths(c, e.paths, pos, Weff);
  SynthStep st;
  st.out_frame = pos;
  st.paths = static_cast<int>(e.paths.size());
  st.truncated = e.truncated;
  const int chosen = choose_path(c, scores, st);
  c.ch.any_truncated |= e.truncated;
  st.committed = commit_path(c, e.paths[chosen], Weff);
  c.ch.steps.push_back(st);
}

// MC_stop and MC_intensity (raw and as scored) along the result.
void features_along_result(SynthContext& c) {
  Choreography& ch = c.ch;
  const int64_t total = c.total;
  ch.mc_stop.resize(total);
  ch.mc_intensity.resize(total);
  ch.mc_intensity_z.resize(total);
  for (int64_t i = 0; i < total; ++i) {
    const PlayItem& it = ch.items[i];
    if (it.frame >= 0) {
      ch.mc_stop[i] = c.timeline.stop[it.frame];
      ch.mc_intensity_z[i] = c.timeline.intensity[it.frame];
      auto [clip, f] = c.g.library.locate(it.frame);
      ch.mc_intensity[i] = static_cast<float>(c.g.library.clips[clip].mc_intensity[f]);
    } else {
      const auto& cached = c.timeline.transition(it.transition);
      ch.mc_stop[i] = cached.first[it.step - 1];
      ch.mc_intensity[i] = cached.second[it.step - 1];
      ch.mc_intensity_z[i] = static_cast<float>(c.timeline.z(ch.mc_intensity[i]));
    }
  }
}

}  // namespace

Choreography synthesize(const MotionGraph& g, const MusicFeatures& music, const SynthParams& p, compute::Backend& backend) {
  const Stopwatch watch;
  SynthContext c{g, music, p, backend, {}, FeatureTimeline(g),
                 std::mt19937_64(static_cast<uint64_t>(p.seed) * 0x9E3779B97F4A7C15ull + 1),
                 ReplayMemory(g.library.frames(), g.motion_params.fps, p)};
  initialize_context(c);
  while (static_cast<int64_t>(c.ch.items.size()) < c.total) synthesis_step(c);
  c.ch.items.resize(c.total);
  features_along_result(c);
  c.ch.seconds = watch.seconds();
  return std::move(c.ch);
}

}  // namespace dg
