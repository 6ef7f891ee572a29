#include "host/synth/synthesis.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/gtc/quaternion.hpp>
#include <map>
#include <numeric>
#include <random>

#include "compute/error.h"

namespace dg {

void SynthParams::describe(ParamTable& t) {
  t.add("window", "s", 0.5, 20.0, &window, "search range T of Eq. 11-12");
  t.add("top-k", "", 1, 1000, &top_k, "paths kept by beat score (BP) before the intensity choice");
  t.add("seed", "", 0, 2147483647, &seed, "random seed (start frame, sampling, random walk)");
  t.add("max-paths", "", 16, 1000000, &max_paths, "paths enumerated per step (beyond this they are sampled)");
  t.add("max-transitions", "", 0, 8, &max_transitions, "transitions per path within one window");
  t.add("min-segment", "s", 0.0, 10.0, &min_segment, "clip motion between two transitions of a path");
  t.add("advance", "", 0.05, 1.0, &advance, "fraction of the window committed per step");
  t.add("start", "frame", -1, 2147483647, &start, "global start frame of the library (-1: from the seed)");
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

Choreography synthesize(const MotionGraph& g, const MusicFeatures& music, const SynthParams& p, compute::Backend& backend) {
  auto t_start = std::chrono::steady_clock::now();
  Choreography ch;
  ch.fps = g.motion_params.fps;
  const double fps = ch.fps;
  const int64_t total = std::max<int64_t>(1, std::llround(music.duration * fps));
  const int W = std::max(1, static_cast<int>(std::lround(p.window * fps)));
  if (music.duration < p.window)
    ch.warnings.push_back("the song (" + format_number(music.duration) + " s) is shorter than the window (" +
                          format_number(p.window) + " s): one window covers it");
  ch.asc_beat = music.beat_on_grid(fps, total);
  ch.asc_intensity = music.intensity_on_grid(fps, total);
  if (music.beats.empty())
    ch.warnings.push_back("the music has no beats: the dance follows intensity alone");
  const bool no_beats = music.beats.empty();

  // Feature timeline: every library frame, then (per step) the transitions the paths use.
  const int64_t N = g.library.frames();
  std::vector<float> stop(N), inten(N);
  for (size_t c = 0; c < g.library.clips.size(); ++c)
    for (size_t f = 0; f < g.library.clips[c].size(); ++f) {
      stop[g.library.offset[c] + f] = static_cast<float>(g.library.clips[c].mc_stop[f]);
      inten[g.library.offset[c] + f] = static_cast<float>(g.library.clips[c].mc_intensity[f]);
    }
  // Normalise intensities (z-scores) so that Eq. 12 is a correlation whatever the units.
  double inten_mean = 0, inten_sd = 1;
  {
    std::vector<float> comp;
    for (int64_t f = 0; f < N; ++f)
      if (g.in_component[f]) comp.push_back(inten[f]);
    inten_mean = mean_of(comp);
    inten_sd = std::max(1e-9, sd_of(comp, inten_mean));
    for (auto& v : inten) v = static_cast<float>((v - inten_mean) / inten_sd);
    ch.asc_intensity_z = ch.asc_intensity;
    const double mm = mean_of(ch.asc_intensity), ss = std::max(1e-9, sd_of(ch.asc_intensity, mm));
    for (auto& v : ch.asc_intensity_z) v = static_cast<float>((v - mm) / ss);
  }

  std::mt19937_64 rng(static_cast<uint64_t>(p.seed) * 0x9E3779B97F4A7C15ull + 1);
  // Start frame.
  std::vector<int64_t> comp_frames;
  for (int64_t f = 0; f < N; ++f)
    if (g.in_component[f]) comp_frames.push_back(f);
  if (static_cast<int64_t>(comp_frames.size()) < total)
    ch.warnings.push_back("the motion graph (" + format_number(comp_frames.size() / fps) + " s of motion) is shorter than the song (" +
                          format_number(music.duration) + " s): the dance loops through it");
  int64_t cur;
  if (p.start >= 0) {
    if (p.start >= N || !g.in_component[p.start])
      throw usage_error("--start " + std::to_string(p.start) + " is not a frame of the motion graph's component (0.." +
                        std::to_string(N - 1) + ")");
    cur = p.start;
  } else {
    cur = comp_frames[std::uniform_int_distribution<size_t>(0, comp_frames.size() - 1)(rng)];
  }
  ch.items.push_back({cur, -1, 0});
  int since = 1 << 20;
  const int min_seg = static_cast<int>(std::lround(p.min_segment * fps));
  std::map<int32_t, std::pair<std::vector<float>, std::vector<float>>> tr_cache;

  while (static_cast<int64_t>(ch.items.size()) < total) {
    const int64_t pos = static_cast<int64_t>(ch.items.size());  // next output frame
    const int Weff = static_cast<int>(std::min<int64_t>(W, total - pos));
    // Enumerate paths level by level (by number of transitions).
    std::vector<Partial> frontier(1);
    frontier[0].last = cur;
    frontier[0].since = since;
    std::vector<std::vector<PathItem>> complete;
    bool truncated = false;
    size_t budget = static_cast<size_t>(p.max_paths);
    for (int level = 0; level <= p.max_transitions && !frontier.empty(); ++level) {
      std::vector<Partial> next;
      std::vector<std::vector<PathItem>> done_here;
      for (const Partial& P : frontier) {
        // Walk along the clip from P.last; at each frame u, optionally leave by a transition.
        int64_t u = P.last;
        int played = 0;  // clip frames after P.last
        while (true) {
          const int len_here = P.length + played;
          // Leaving early is allowed where the clip ends (a dead end) and nothing else leads on.
          const bool dead_end = g.next_in_clip(u) < 0;
          if (level < p.max_transitions && (P.since + played >= min_seg || dead_end) && len_here < Weff) {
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
              if (Q.length >= Weff) done_here.push_back(std::move(Q.items));
              else next.push_back(std::move(Q));
            }
          }
          if (len_here >= Weff) {
            std::vector<PathItem> items = P.items;
            if (played > 0) items.push_back({P.last + 1, played, false});
            done_here.push_back(std::move(items));
            break;
          }
          const int64_t nx = g.next_in_clip(u);
          if (nx < 0) break;  // dead end: only transitions lead on
          u = nx;
          ++played;
        }
      }
      // The bound: sample (deterministically from the seed) when a level overflows it.
      const size_t produced = done_here.size() + next.size();
      if (produced > budget) {
        truncated = true;
        std::vector<size_t> idx(produced);
        std::iota(idx.begin(), idx.end(), 0);
        std::shuffle(idx.begin(), idx.end(), rng);
        idx.resize(budget);
        std::sort(idx.begin(), idx.end());
        std::vector<std::vector<PathItem>> d2;
        std::vector<Partial> n2;
        for (size_t i : idx) {
          if (i < done_here.size()) d2.push_back(std::move(done_here[i]));
          else n2.push_back(std::move(next[i - done_here.size()]));
        }
        done_here.swap(d2);
        next.swap(n2);
      }
      budget -= std::min(budget, done_here.size());
      for (auto& d : done_here) complete.push_back(std::move(d));
      frontier.swap(next);
      if (budget == 0) {
        truncated = truncated || !frontier.empty();
        break;
      }
    }
    if (complete.empty()) {
      // No path fills the window within the bounds: walk greedily (continue, else the first
      // transition); the component guarantees a way on.
      ch.warnings.push_back("step at " + format_number(pos / fps) + " s: no path within the bounds; walked on greedily");
      std::vector<PathItem> items;
      int64_t u = cur;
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
      complete.push_back(items);
    }

    // Score all paths in one batch on the backend (Eq. 11 and the Eq. 12 sum).
    const int paths = static_cast<int>(complete.size());
    int max_seg = 1;
    for (auto& c : complete) max_seg = std::max<int>(max_seg, c.size());
    // The timeline: the library's frames, then this step's transitions (appended anew each step).
    stop.resize(N);
    inten.resize(N);
    std::vector<float>& tl_stop = stop;
    std::vector<float>& tl_inten = inten;
    std::map<int32_t, int32_t> tr_offset;
    std::vector<int32_t> seg_off(static_cast<size_t>(paths) * max_seg, 0), seg_len(seg_off.size(), 0);
    for (int pi = 0; pi < paths; ++pi) {
      for (size_t j = 0; j < complete[pi].size(); ++j) {
        const PathItem& it = complete[pi][j];
        int32_t off;
        if (it.transition) {
          auto found = tr_offset.find(static_cast<int32_t>(it.start));
          if (found == tr_offset.end()) {
            auto& cache = tr_cache[static_cast<int32_t>(it.start)];
            if (cache.first.empty()) {
              transition_features(g, g.transitions[it.start], cache.first, cache.second);
            }
            off = static_cast<int32_t>(tl_stop.size());
            tl_stop.insert(tl_stop.end(), cache.first.begin(), cache.first.end());
            for (float v : cache.second) tl_inten.push_back(static_cast<float>(v));
            tr_offset[static_cast<int32_t>(it.start)] = off;
          } else {
            off = found->second;
          }
        } else {
          off = static_cast<int32_t>(it.start);
        }
        seg_off[static_cast<size_t>(pi) * max_seg + j] = off;
        seg_len[static_cast<size_t>(pi) * max_seg + j] = it.len;
      }
    }
    // Transition intensities are cached raw; normalise the appended ones like the clip frames.
    for (size_t i = N; i < tl_inten.size(); ++i) tl_inten[i] = static_cast<float>((tl_inten[i] - inten_mean) / inten_sd);
    std::vector<float> mbeat(Weff), minten(Weff);
    for (int k = 0; k < Weff; ++k) {
      mbeat[k] = ch.asc_beat[pos + k];
      minten[k] = ch.asc_intensity_z[pos + k];
    }
    std::vector<float> beat_score(paths), inten_score(paths);
    compute::PathScoreInput in{tl_stop, tl_inten, seg_off, seg_len, paths, max_seg, Weff, mbeat, minten};
    compute::PathScoreOutput out{beat_score, inten_score};
    backend.path_score(in, out);

    // Choose: BP = top-k by beat score; then the best intensity correlation among them.
    std::vector<int> order(paths);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return beat_score[a] > beat_score[b]; });
    int chosen = order[0];
    if (p.random_walk) {
      chosen = std::uniform_int_distribution<int>(0, paths - 1)(rng);
    } else if (no_beats) {
      chosen = static_cast<int>(std::max_element(inten_score.begin(), inten_score.end()) - inten_score.begin());
    } else if (!p.rhythm_only) {
      const int k = std::min(p.top_k, paths);
      chosen = order[0];
      for (int i = 1; i < k; ++i)
        if (inten_score[order[i]] > inten_score[chosen]) chosen = order[i];
    }
    SynthStep st;
    st.out_frame = pos;
    st.paths = paths;
    st.truncated = truncated;
    st.best_beat = beat_score[order[0]];
    st.chosen_beat = beat_score[chosen];
    st.chosen_intensity = inten_score[chosen];
    ch.any_truncated |= truncated;

    // Commit the first `advance` of the window (never stopping inside a transition).
    const int commit = std::max(1, static_cast<int>(std::lround(p.advance * Weff)));
    int committed = 0;
    bool after_transition = false;  // a transition's destination frame is always committed with it
    for (const PathItem& it : complete[chosen]) {
      if (committed >= commit && !it.transition && !after_transition) break;
      after_transition = it.transition;
      if (it.transition) {
        const Transition& t = g.transitions[it.start];
        for (int k = 1; k < t.duration; ++k) ch.items.push_back({-1, static_cast<int32_t>(it.start), k});
        committed += t.duration - 1;
        since = 0;
      } else {
        const int take = std::min(it.len, std::max(1, commit - committed));
        for (int k = 0; k < take; ++k) ch.items.push_back({it.start + k, -1, 0});
        committed += take;
        since += take;
        cur = it.start + take - 1;
        if (take < it.len) break;
      }
    }
    st.committed = committed;
    ch.steps.push_back(st);
  }
  ch.items.resize(total);

  // Motion features along the result.
  ch.mc_stop.resize(total);
  ch.mc_intensity.resize(total);
  ch.mc_intensity_z.resize(total);
  for (int64_t i = 0; i < total; ++i) {
    const PlayItem& it = ch.items[i];
    if (it.frame >= 0) {
      ch.mc_stop[i] = stop[it.frame];
      ch.mc_intensity_z[i] = inten[it.frame];
      auto [c, f] = g.library.locate(it.frame);
      ch.mc_intensity[i] = static_cast<float>(g.library.clips[c].mc_intensity[f]);
    } else {
      auto& cache = tr_cache[it.transition];
      if (cache.first.empty()) transition_features(g, g.transitions[it.transition], cache.first, cache.second);
      ch.mc_stop[i] = cache.first[it.step - 1];
      ch.mc_intensity[i] = cache.second[it.step - 1];
      ch.mc_intensity_z[i] = ch.mc_intensity[i];  // replaced below
    }
  }
  for (int64_t i = 0; i < total; ++i)
    if (ch.items[i].frame < 0) ch.mc_intensity_z[i] = static_cast<float>((ch.mc_intensity[i] - inten_mean) / inten_sd);
  ch.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return ch;
}

// ---- poses -------------------------------------------------------------------------------

namespace {

double yaw_of(const glm::dmat3& R) {
  const glm::dvec3 fwd = R[1];  // frontal axis
  return std::atan2(fwd.x, fwd.z);
}
glm::dmat3 yaw_matrix(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return glm::dmat3(glm::dvec3(c, 0, -s), glm::dvec3(0, 1, 0), glm::dvec3(s, 0, c));
}
double wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}
double hermite(double p0, double v0, double p1, double v1, double s, double T) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * v0 * T + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * v1 * T;
}

// A rigid placement on the floor: rotation about Y, then a translation.
struct Placement {
  double yaw = 0;
  glm::dvec3 shift{0.0};
  glm::dvec3 apply(const glm::dvec3& p) const { return yaw_matrix(yaw) * p + shift; }
  glm::dmat3 rotate(const glm::dmat3& R) const { return yaw_matrix(yaw) * R; }
};

Pose rebuild(const BodyFrame& b, const std::array<glm::dvec3, kLinks>& links, const std::array<double, kLinks>& lengths) {
  Pose j;
  j[kHips] = b.t;
  for (int l = 0; l < kLinks; ++l) j[kModelLinks[l].to] = j[kModelLinks[l].from] + b.R * links[l] * lengths[l];
  return j;
}

glm::dvec3 root_velocity(const MotionClip& c, int f) {
  const int a = std::max(0, f - 1), b = std::min<int>(c.size() - 1, f + 1);
  return a == b ? glm::dvec3(0.0) : (c.frames[b].t - c.frames[a].t) / double(b - a);
}
double yaw_rate(const MotionClip& c, int f) {
  const int a = std::max(0, f - 1), b = std::min<int>(c.size() - 1, f + 1);
  return a == b ? 0.0 : wrap(yaw_of(c.frames[b].R) - yaw_of(c.frames[a].R)) / double(b - a);
}

}  // namespace

std::vector<OutputFrame> pose_sequence(const MotionGraph& g, const Choreography& ch) {
  std::vector<OutputFrame> out(ch.items.size());
  if (ch.items.empty()) return out;
  const auto& lib = g.library;
  // Start: the first clip frame placed at the origin, facing +Z.
  Placement place;
  {
    auto [c, f] = lib.locate(ch.items[0].frame);
    const BodyFrame& b = lib.clips[c].frames[f];
    place.yaw = -yaw_of(b.R);
    const glm::dvec3 t = yaw_matrix(place.yaw) * b.t;
    place.shift = glm::dvec3(-t.x, 0, -t.z);
  }
  size_t i = 0;
  while (i < ch.items.size()) {
    const PlayItem& it = ch.items[i];
    if (it.frame >= 0) {
      auto [c, f] = lib.locate(it.frame);
      const MotionClip& clip = lib.clips[c];
      OutputFrame& o = out[i];
      o.body.R = place.rotate(clip.frames[f].R);
      o.body.t = place.apply(clip.frames[f].t);
      o.links = clip.links[f];
      o.joints = rebuild(o.body, o.links, clip.lengths);
      o.mc_stop = ch.mc_stop[i];
      o.mc_intensity = ch.mc_intensity[i];
      ++i;
      continue;
    }
    // A transition: items i .. i+T-2 are its steps; the destination frame follows.
    const Transition& t = g.transitions[it.transition];
    const int T = t.duration;
    auto [ca, fa] = lib.locate(t.from);
    auto [cb, fb] = lib.locate(t.to);
    const MotionClip& A = lib.clips[ca];
    const MotionClip& B = lib.clips[cb];
    // World state at the source frame, under the current placement.
    const glm::dmat3 Ra = place.rotate(A.frames[fa].R);
    const glm::dvec3 pa = place.apply(A.frames[fa].t);
    const glm::dvec3 va = yaw_matrix(place.yaw) * root_velocity(A, fa);
    const double ya = yaw_of(Ra), wa = yaw_rate(A, fa);
    // The destination is placed so that its frontal direction continues the source's and its
    // floor position continues the source's motion over the transition.
    Placement next;
    next.yaw = wrap(ya - yaw_of(B.frames[fb].R));
    const glm::dvec3 vb = yaw_matrix(next.yaw) * root_velocity(B, fb);
    const double wb = yaw_rate(B, fb);
    const glm::dvec3 pb_floor = pa + 0.5 * (va + vb) * double(T);
    const glm::dvec3 rb = yaw_matrix(next.yaw) * B.frames[fb].t;
    next.shift = glm::dvec3(pb_floor.x - rb.x, 0, pb_floor.z - rb.z);
    const glm::dmat3 Rb = next.rotate(B.frames[fb].R);
    const glm::dvec3 pb = next.apply(B.frames[fb].t);
    const double yb = ya;  // by construction
    // Tilt (yaw removed) of both ends, interpolated on the rotation group.
    const glm::dquat qa = glm::quat_cast(yaw_matrix(-ya) * Ra);
    glm::dquat qb = glm::quat_cast(yaw_matrix(-yb) * Rb);
    auto links = transition_links(lib, t.from, t.to, T);
    std::array<double, kLinks> len;
    for (int k = 1; k < T && i < ch.items.size(); ++k, ++i) {
      const double s = double(k) / T;
      const double w = s * s * (3 - 2 * s);
      OutputFrame& o = out[i];
      const double yaw = hermite(ya, wa, ya + wrap(yb - ya), wb, s, T);
      const glm::dquat q = glm::slerp(qa, qb, w);
      o.body.R = yaw_matrix(yaw) * glm::mat3_cast(q);
      for (int a = 0; a < 3; ++a) o.body.t[a] = hermite(pa[a], va[a], pb[a], vb[a], s, T);
      o.links = links[k];
      for (int l = 0; l < kLinks; ++l) len[l] = (1 - s) * A.lengths[l] + s * B.lengths[l];
      o.joints = rebuild(o.body, o.links, len);
      o.mc_stop = ch.mc_stop[i];
      o.mc_intensity = ch.mc_intensity[i];
    }
    place = next;
  }
  return out;
}

}  // namespace dg
