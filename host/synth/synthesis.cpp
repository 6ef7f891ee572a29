#include "host/synth/synthesis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <tuple>

#include "host/synth/pose_sequence.h"
#include "host/util/error.h"
#include "host/util/series.h"
#include "host/util/signal.h"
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
       "beat-score cost of a path that replays its whole window once (older plays; 0: off; at 0.5 a loud song could come back to the library's liveliest stretches every 10 s)"},
      {"reuse-half-life", "s", 1.0, 3600.0, &SynthParams::reuse_half_life,
       "how fast the memory of a played frame fades"},
      {"mood-quiet-lufs", "LUFS", -70.0, 0.0, &SynthParams::mood_quiet_lufs,
       "integrated loudness (EBU R128) of the calmest mood (GTZAN's quiet classical and jazz: -30)"},
      {"mood-loud-lufs", "LUFS", -70.0, 0.0, &SynthParams::mood_loud_lufs,
       "integrated loudness of the liveliest mood (mastered pop and hip-hop: -12 to -8)"},
      {"mood-sparse-onsets", "1/s", 0.0, 50.0, &SynthParams::mood_sparse_onsets, "onset density of the calmest mood"},
      {"mood-dense-onsets", "1/s", 0.0, 50.0, &SynthParams::mood_dense_onsets, "onset density of the liveliest mood"},
      {"mood-density-share", "", 0.0, 1.0, &SynthParams::mood_density_share, "share of onset density in the mood (the rest is loudness)"},
      {"energy-calm", "", 0.0, 1.0, &SynthParams::energy_calm,
       "target percentile of the library's motion energy for the calmest mood; in Eq. 12, frames of lower MC_intensity count as this (calm is slow motion, not standing)"},
      {"energy-lively", "", 0.0, 1.0, &SynthParams::energy_lively, "target percentile for the liveliest mood (at 0.9 a loud 30 s song came back to the 15-clip library's liveliest tenth often enough that a third of its frames repeated earlier poses; at 0.8 a quarter)"},
      {"passage-gain", "", 0.0, 1.0, &SynthParams::passage_gain,
       "within the song, the target percentile rises this much per standard deviation of momentary loudness above its mean (louder passages, livelier motion)"},
      {"passage-min-db", "dB", 0.1, 20.0, &SynthParams::passage_min_db,
       "the standard deviation the passages are measured in is at least this (a flat song's ripples stay ripples)"},
      {"passage-smooth", "s", 0.0, 10.0, &SynthParams::passage_smooth, "Gaussian smoothing of the momentary loudness"},
      {"mood-weight", "", 0.0, 100.0, &SynthParams::mood_weight,
       "the mood term's cost, before BP is chosen: a path whose energy is off its target by 1 (half the scale) on average loses this x the step's best beat score (0: off)"},
      {"skate-weight", "", 0.0, 100.0, &SynthParams::skate_weight,
       "among BP, a frame whose feet skate on the floor 1 h/s (where the cleanup cannot hold a foot: moving, or swept by a transition) costs this much of Eq. 12's match, whose products lie in [-1, 1] per frame (0: off)"},
      {"beat-snap", "s", 0.0, 0.5, &SynthParams::beat_snap,
       "a chosen hand stop this near a beat is moved onto it by a time warp of the dance (2 x Eq. 1's sigma1: the stops Eq. 11 still credits, at exp(-2) of a hit; 0: off, as under --random-walk)"},
      {"beat-snap-rate", "", 0.01, 1.0, &SynthParams::beat_snap_rate,
       "the warp's playback speed stays within 1/(1+r) .. 1+r of the capture's (a dancer's rubato, within the angular speeds the transitions keep)"},
      {"hold-frames-s", "s", 0.0, 1e6, &SynthParams::hold_frames_s,
       "dances up to this long keep their frames in memory (536 B a frame); a longer one keeps them in an unnamed temporary file in TMPDIR with this many in memory, and writes its MP4 in fragments (no index held): its memory, never its results"},
      {"rhythm-only", "", 0, 0, &SynthParams::rhythm_only, "ignore intensity: choose by the beat score alone (the paper's Fig. 8 comparison)"},
      {"random-walk", "", 0, 0, &SynthParams::random_walk, "walk the same graph at random (baseline)"},
  };
  return table;
}

const std::vector<ParamRule>& SynthParams::param_rules() {
  static const std::vector<ParamRule> rules = {{"rhythm-only", "random-walk", ParamRule::Exclusive},
                                               {"mood-quiet-lufs", "mood-loud-lufs"},
                                               {"mood-sparse-onsets", "mood-dense-onsets"},
                                               {"energy-calm", "energy-lively"}};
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

}  // namespace

TransitionFeatures transition_features(const MotionGraph& g, int32_t index) {
  const Transition& t = g.transitions[index];
  auto [ca, fa] = g.library.locate(t.from);
  auto [cb, fb] = g.library.locate(t.to);
  const MotionClip& A = g.library.clips[ca];
  const MotionClip& B = g.library.clips[cb];
  TransitionFeatures tf;
  for (int k = 1; k < t.duration; ++k) {
    const double w = double(k) / t.duration;
    const int ia = std::min<int>(A.size() - 1, fa + k);
    const int ib = std::max(0, fb - t.duration + k);
    auto blend = [&](const std::vector<double>& a, const std::vector<double>& b) {
      return static_cast<float>((1 - w) * (a.empty() ? 0.0 : a[ia]) + w * (b.empty() ? 0.0 : b[ib]));
    };
    tf.stop.push_back(blend(A.mc_stop, B.mc_stop));
    tf.intensity.push_back(blend(A.mc_intensity, B.mc_intensity));
    tf.energy.push_back(blend(A.energy, B.energy));
  }
  tf.skate = transition_skate(g, index);
  return tf;
}

namespace {

// A motion feature as its percentile among the component's frames, mapped to [-1, 1] (the scale
// the song's energy target is on), with everything below `floor` counted as `floor`.
class PercentileScale {
 public:
  PercentileScale(const MotionGraph& g, std::vector<double> MotionClip::*feature, double floor) : floor_(floor) {
    const MotionLibrary& lib = g.library;
    for (size_t c = 0; c < lib.clips.size(); ++c) {
      const std::vector<double>& v = lib.clips[c].*feature;
      for (size_t f = 0; f < lib.clips[c].size(); ++f)
        if (g.in_component[lib.offset[c] + f]) sorted_.push_back(v.empty() ? 0.0 : v[f]);
    }
    std::sort(sorted_.begin(), sorted_.end());
  }
  // Mid-rank percentile, so that the many equal values (zero where no hand stops) share one.
  double percentile(double raw) const {
    if (sorted_.empty()) return 0.5;
    const auto lo = std::lower_bound(sorted_.begin(), sorted_.end(), raw);
    const auto hi = std::upper_bound(lo, sorted_.end(), raw);
    return (double(lo - sorted_.begin()) + double(hi - sorted_.begin())) / (2.0 * sorted_.size());
  }
  float scaled(double raw) const { return static_cast<float>(2 * std::max(floor_, percentile(raw)) - 1); }

 private:
  double floor_;
  std::vector<double> sorted_;
};

// The feature timeline the path scorer reads: MC_stop, MC_intensity and the motion energy (both
// on the energy target's scale) of every library frame, then, per step, the transitions that
// step's paths use. Transition features are computed once and cached raw.
class FeatureTimeline {
 public:
  FeatureTimeline(const MotionGraph& g, double calm)
      : g_(g), intensity_scale_(g, &MotionClip::mc_intensity, calm), energy_scale_(g, &MotionClip::energy, 0.0),
        library_frames_(g.library.frames()) {
    stop.resize(library_frames_);
    intensity.resize(library_frames_);
    energy.resize(library_frames_);
    skate.resize(library_frames_);
    reuse.assign(library_frames_, 0.0f);
    const MotionLibrary& lib = g.library;
    for (size_t c = 0; c < lib.clips.size(); ++c)
      for (size_t f = 0; f < lib.clips[c].size(); ++f) {
        const MotionClip& clip = lib.clips[c];
        stop[lib.offset[c] + f] = static_cast<float>(clip.mc_stop[f]);
        intensity[lib.offset[c] + f] = intensity_scale_.scaled(clip.mc_intensity[f]);
        energy[lib.offset[c] + f] = energy_scale_.scaled(clip.energy.empty() ? 0.0 : clip.energy[f]);
        skate[lib.offset[c] + f] = clip.foot_skate.empty() ? 0.0f : static_cast<float>(clip.foot_skate[f]);
      }
  }
  // Back to the library frames alone, for the next step's transitions.
  void begin_step() {
    stop.resize(library_frames_);
    intensity.resize(library_frames_);
    energy.resize(library_frames_);
    skate.resize(library_frames_);
    reuse.resize(library_frames_);
    step_offset_.clear();
  }
  // The timeline offset of transition t's steps, appending them on first use in this step.
  int32_t transition_offset(int32_t t) {
    if (auto found = step_offset_.find(t); found != step_offset_.end()) return found->second;
    const TransitionFeatures& cached = transition(t);
    const int32_t off = static_cast<int32_t>(stop.size());
    stop.insert(stop.end(), cached.stop.begin(), cached.stop.end());
    for (float v : cached.intensity) intensity.push_back(intensity_scale_.scaled(v));
    for (float v : cached.energy) energy.push_back(energy_scale_.scaled(v));
    skate.insert(skate.end(), cached.skate.begin(), cached.skate.end());
    reuse.resize(stop.size(), 0.0f);  // transition frames are new motion
    step_offset_[t] = off;
    return off;
  }
  // The raw features at steps 1..T-1 of transition t.
  const TransitionFeatures& transition(int32_t t) {
    auto& cached = cache_[t];
    if (cached.stop.empty()) cached = transition_features(g_, t);
    return cached;
  }
  float scaled_intensity(double raw) const { return intensity_scale_.scaled(raw); }

  std::vector<float> stop, intensity, energy, skate;
  std::vector<float> reuse;  // the replay penalty of each entry (ReplayMemory writes the library's)

 private:
  const MotionGraph& g_;
  PercentileScale intensity_scale_, energy_scale_;
  int64_t library_frames_;
  std::map<int32_t, TransitionFeatures> cache_;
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
  bool on() const { return on_; }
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

// Whether a path plays one of its own clip frames twice (the replay memory sees only committed
// frames, so a loop inside the window is caught here).
bool replays_itself(const Path& path) {
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i].transition) continue;  // its start is a transition index, not a frame
    for (size_t j = i + 1; j < path.size(); ++j)
      if (!path[j].transition && path[i].start < path[j].start + path[j].len && path[j].start < path[i].start + path[i].len)
        return true;
  }
  return false;
}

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

// The song side of Eq. 12's scale: the mood sets the level, the momentary loudness the passages.
void energy_target(const MusicFeatures& music, const SynthParams& p, double fps, int64_t total, Choreography& ch) {
  auto unit = [](double v, double lo, double hi) { return hi > lo ? std::clamp((v - lo) / (hi - lo), 0.0, 1.0) : 0.5; };
  const double loud = unit(music.loudness.integrated_lufs, p.mood_quiet_lufs, p.mood_loud_lufs);
  const double dense = unit(music.onset_density, p.mood_sparse_onsets, p.mood_dense_onsets);
  ch.mood = (1 - p.mood_density_share) * loud + p.mood_density_share * dense;
  const double level = p.energy_calm + (p.energy_lively - p.energy_calm) * ch.mood;
  // Passages: the smoothed momentary loudness in standard deviations from its mean over the
  // song's audible part (at least passage-min-db, so that a flat song's ripples stay small). The
  // deviation is the smoothed curve's own: the raw curve's, most of it the beat's ripple, made
  // every passage a fraction of the gain asked.
  // (On the output grid, in a store with the curves' limits; heard is the unsmoothed level's.)
  auto level_at = [&](int64_t i) {
    return music.loudness.momentary_lufs.empty() ? 0.0 : music.loudness.momentary_at(double(i) / fps);
  };
  auto heard = [&](int64_t i) { return level_at(i) > Loudness::kFloorLufs; };
  BlockStore<double> m(ch.energy_target.limits(), "the dance's loudness curve");
  for (int64_t i = 0; i < total; ++i) m.push_back(level_at(i));
  gaussian_smooth(m, p.passage_smooth * fps);
  double mean = 0, sq = 0;
  int64_t audible = 0;
  for (int64_t i = 0; i < total; ++i)
    if (heard(i)) mean += m[i], sq += m[i] * m[i], ++audible;
  mean = audible ? mean / audible : 0;
  const double sd = std::max(p.passage_min_db, audible ? std::sqrt(std::max(0.0, sq / audible - mean * mean)) : 0.0);
  ch.energy_target.resize(total);
  for (int64_t i = 0; i < total; ++i) {
    const double passage = audible ? std::clamp((m[i] - mean) / sd, -2.0, 2.0) : 0.0;
    const double target = std::clamp(level + p.passage_gain * passage, p.energy_calm, p.energy_lively);
    ch.energy_target[i] = static_cast<float>(2 * target - 1);
  }
}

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
  // Every per-frame curve of the dance with the frames' limits (frame_store.h).
  const BlockLimits limits = BlockLimits::holding(p.hold_frames_s * fps);
  ch.items = BlockStore<PlayItem>(limits, "the dance's play list");
  for (FrameCurve* curve : {&ch.asc_beat, &ch.asc_intensity, &ch.mc_stop, &ch.mc_intensity, &ch.energy_target, &ch.mc_intensity_scaled})
    *curve = FrameCurve(limits, "the dance's feature curves");
  c.music.beat_grid(fps, static_cast<size_t>(c.total), [&ch](float v) { ch.asc_beat.push_back(v); });
  c.music.intensity_grid(fps, static_cast<size_t>(c.total), [&ch](float v) { ch.asc_intensity.push_back(v); });
  if (c.music.beats.empty()) ch.warnings.push_back("the music has no beats: the dance follows intensity alone");
  energy_target(c.music, p, fps, c.total, ch);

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
  std::vector<float> beat, intensity, reuse, mood, skate;
  std::vector<uint8_t> replays;  // replays a frame inside the reuse window, or its own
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
  std::vector<float> mbeat(Weff), minten(Weff);
  PathScores s{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)};
  for (int k = 0; k < Weff; ++k) {
    mbeat[k] = c.ch.asc_beat[pos + k];
    minten[k] = c.ch.energy_target[pos + k];
  }
  // Eq. 12's product and the mood term read the same target (the mood term's by frame).
  compute::PathScoreInput in{tl.stop, tl.intensity, seg_off, seg_len, n, max_seg, Weff, mbeat, minten, tl.reuse,
                             tl.energy, minten, tl.skate};
  compute::PathScoreOutput out{s.beat, s.intensity, s.reuse, s.mood, s.skate};
  c.backend.path_score(in, out);
  s.replays.resize(n);
  for (int pi = 0; pi < n; ++pi) s.replays[pi] = s.reuse[pi] >= ReplayMemory::kRecent || (c.memory.on() && replays_itself(paths[pi]));
  return s;
}

// The random-walk baseline: each decision taken uniformly among the ways on, as a walker on the
// graph takes them (how long to stay in the clip, then which transition, and so on), not a uniform
// draw over whole paths. Clusters of alike, still poses hold most of the paths (every frame of
// them has transitions to every other), and a uniform draw stood the figure still in 87% of its
// frames where the clips stand in 25%.
int random_descent(const std::vector<Path>& paths, std::mt19937_64& rng) {
  std::vector<int> alive(paths.size());
  std::iota(alive.begin(), alive.end(), 0);
  for (size_t depth = 0; alive.size() > 1; ++depth) {
    // The distinct next items (a path that has ended is one more way: stop here), first seen first.
    std::vector<std::vector<int>> ways;
    std::map<std::tuple<int64_t, int32_t, bool>, size_t> way_of;
    for (int i : alive) {
      const Path& p = paths[i];
      const auto key = depth < p.size() ? std::make_tuple(p[depth].start, p[depth].len, p[depth].transition)
                                        : std::make_tuple(int64_t(-1), int32_t(-1), false);
      auto [it, fresh] = way_of.emplace(key, ways.size());
      if (fresh) ways.emplace_back();
      ways[it->second].push_back(i);
    }
    alive = ways[std::uniform_int_distribution<size_t>(0, ways.size() - 1)(rng)];
    if (ways.size() == 1 && depth >= paths[alive[0]].size()) break;  // identical paths
  }
  return alive.empty() ? 0 : alive[0];
}

// BP = the top-k paths by beat score, less the replay penalty, less mood-weight x the mean
// distance of the path's motion energy from the energy target (the mood term), among the paths that
// replay no frame inside the reuse window (all paths when every one does); among BP, the best
// Eq. 12 match less skate-weight x the skate of its feet. (Random walk: random_descent; no beats: the
// match alone; rhythm only: the beat score alone.)
int choose_path(SynthContext& c, const std::vector<Path>& paths, const PathScores& s, int Weff, SynthStep& st) {
  const int n = static_cast<int>(s.beat.size());
  bool any_fresh = false;
  for (int i = 0; i < n && !any_fresh; ++i) any_fresh = !s.replays[i];
  std::vector<int> order;
  for (int i = 0; i < n; ++i)
    if (!any_fresh || !s.replays[i]) order.push_back(i);
  // When every path replays recent frames, the fewest replays win.
  // The mood term in units of this step's best beat score, so that its weight means the same
  // whatever the library's stops are worth (strong stops come with energetic motion).
  const float best_beat = std::max(1e-6f, *std::max_element(s.beat.begin(), s.beat.end()));
  const float mood_weight = c.p.rhythm_only ? 0.0f : static_cast<float>(c.p.mood_weight) * best_beat;
  auto key = [&](int i) {
    return s.beat[i] - s.reuse[i] - mood_weight * s.mood[i] / static_cast<float>(Weff);
  };
  // Among BP the intensity match decides, less the feet's skate on the same per-frame scale.
  const float skate_weight = static_cast<float>(c.p.skate_weight);
  auto match = [&](int i) { return s.intensity[i] - skate_weight * s.skate[i]; };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) > key(b); });
  int chosen = order[0];
  if (c.p.random_walk) {
    chosen = random_descent(paths, c.rng);
  } else if (c.music.beats.empty()) {
    for (int i : order)
      if (match(i) - s.reuse[i] > match(chosen) - s.reuse[chosen]) chosen = i;
  } else if (!c.p.rhythm_only) {
    const int k = std::min<int>(c.p.top_k, static_cast<int>(order.size()));
    for (int i = 1; i < k; ++i)
      if (match(order[i]) > match(chosen)) chosen = order[i];
  }
  st.every_path_replays = !any_fresh;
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
  const int chosen = choose_path(c, e.paths, scores, Weff, st);
  c.ch.any_truncated |= e.truncated;
  st.committed = commit_path(c, e.paths[chosen], Weff);
  c.ch.steps.push_back(st);
}

// MC_stop and MC_intensity (raw and on Eq. 12's scale) along the result.
void features_along_result(SynthContext& c) {
  Choreography& ch = c.ch;
  const int64_t total = c.total;
  ch.mc_stop.resize(total);
  ch.mc_intensity.resize(total);
  ch.mc_intensity_scaled.resize(total);
  for (int64_t i = 0; i < total; ++i) {
    const PlayItem& it = ch.items[i];
    if (it.frame >= 0) {
      ch.mc_stop[i] = c.timeline.stop[it.frame];
      ch.mc_intensity_scaled[i] = c.timeline.intensity[it.frame];
      auto [clip, f] = c.g.library.locate(it.frame);
      ch.mc_intensity[i] = static_cast<float>(c.g.library.clips[clip].mc_intensity[f]);
    } else {
      const auto& cached = c.timeline.transition(it.transition);
      ch.mc_stop[i] = cached.stop[it.step - 1];
      ch.mc_intensity[i] = cached.intensity[it.step - 1];
      ch.mc_intensity_scaled[i] = c.timeline.scaled_intensity(ch.mc_intensity[i]);
    }
  }
}

}  // namespace

Choreography synthesize(const MotionGraph& g, const MusicFeatures& music, const SynthParams& p, compute::Backend& backend) {
  const Stopwatch watch;
  SynthContext c{g, music, p, backend, {}, FeatureTimeline(g, p.energy_calm),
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
