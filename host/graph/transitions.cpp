#include "host/graph/transitions.h"

#include <algorithm>
#include <cmath>

#include "host/graph/candidates.h"

#include "host/util/signal.h"

namespace dg {

namespace {
double cosine(const glm::dvec3& a, const glm::dvec3& b) {
  return std::clamp(glm::dot(a, b) / std::max(1e-12, glm::length(a) * glm::length(b)), -1.0, 1.0);
}
double angle(const glm::dvec3& a, const glm::dvec3& b) { return std::acos(cosine(a, b)); }
// At least acos(c): acos(c) = 2 asin(sqrt((1 - c) / 2)) and asin(x) <= pi x / 2 on [0, 1]; with a
// margin far wider than the rounding of either side.
double angle_bound(double c) { return M_PI * std::sqrt(std::max(0.0, (1 - c) / 2)) * (1 + 1e-6) + 1e-12; }
}  // namespace

std::array<double, kLinks> max_angular_speeds(const MotionLibrary& lib, double percentile) {
  std::array<double, kLinks> out{};
  for (int l = 0; l < kLinks; ++l) {
    std::vector<double> w;
    for (auto& c : lib.clips)
      for (size_t f = 0; f + 1 < c.size(); ++f) w.push_back(angle(c.links[f][l], c.links[f + 1][l]) * c.fps);
    if (!w.empty()) out[l] = std::max(dg::percentile(std::move(w), percentile / 100.0), 0.5);
  }
  return out;
}

double max_tilt_speed(const MotionLibrary& lib, double percentile) {
  std::vector<double> w;
  for (auto& c : lib.clips)
    for (size_t f = 0; f + 1 < c.frames.size(); ++f) w.push_back(tilt_angle(c.frames[f].R, c.frames[f + 1].R) * c.fps);
  return w.empty() ? 0.5 : std::max(dg::percentile(std::move(w), percentile / 100.0), 0.5);
}

double max_rise_speed(const MotionLibrary& lib, double percentile) {
  std::vector<double> w;
  for (auto& c : lib.clips)
    for (size_t f = 0; f + 1 < c.frames.size(); ++f) w.push_back(std::abs(c.frames[f + 1].t.y - c.frames[f].t.y) * c.fps);
  return w.empty() ? 0.1 : std::max(dg::percentile(std::move(w), percentile / 100.0), 0.1);
}

TransitionLimits transition_limits(const MotionLibrary& lib, double percentile) {
  return {max_angular_speeds(lib, percentile), max_tilt_speed(lib, percentile), max_rise_speed(lib, percentile)};
}

namespace {

// A link's ends for Eq. 10: its directions and velocities at frames a and b (the same for every
// duration tried, so taken once per pair).
struct LinkEnds {
  glm::dvec3 va, vb, da, db;
};

LinkEnds link_ends(const MotionClip& A, int fa, const MotionClip& B, int fb, int l) {
  return {A.links[fa][l], B.links[fb][l], link_velocity(A, fa, l), link_velocity(B, fb, l)};
}

// Eq. 10's cubic for one link between frames a and b over T frames: v(f) = c3 f^3 + c2 f^2 + da f + va.
struct LinkCubic {
  glm::dvec3 va, vb, da, c3, c2;
  LinkCubic(const LinkEnds& e, int T) : va(e.va), vb(e.vb), da(e.da) {
    const double Td = T;  // f in frames
    c3 = (Td * (e.db - da) - 2.0 * (vb - va - da * Td)) / (Td * Td * Td);
    c2 = (-Td * (e.db - da) + 3.0 * (vb - va - da * Td)) / (Td * Td);
  }
  // The curve before renormalising (the direction at() gives), or at() where it vanishes: the
  // step test needs only the directions, and renormalising first cost three divisions a point.
  glm::dvec3 raw(int f, int T) const {
    const double x = f;
    glm::dvec3 v = x * x * x * c3 + x * x * c2 + x * da + va;
    return glm::length(v) > 1e-9 ? v : (f * 2 < T ? va : vb);
  }
  glm::dvec3 at(int f, int T) const {
    const double x = f;
    glm::dvec3 v = x * x * x * c3 + x * x * c2 + x * da + va;
    const double len = glm::length(v);
    return len > 1e-9 ? v / len : (f * 2 < T ? va : vb);
  }
};

// What one step of a link may turn at a clip's frame rate, and the cosines that decide a step
// clearly within or beyond it (by far more than acos's own rounding) without taking the acos.
struct StepLimit {
  double limit = 0;                          // rad/s, the link's maximum with a hair of slack
  double cos_sure_ok = 0, cos_sure_fast = 0;
  bool any_step = false;                     // every angle is within it
};

std::array<StepLimit, kLinks> step_limits(const std::array<double, kLinks>& omega_max, double fps) {
  std::array<StepLimit, kLinks> out;
  for (int l = 0; l < kLinks; ++l) {
    StepLimit& s = out[l];
    s.limit = omega_max[l] * 1.0000001;
    const double step = s.limit / fps;  // rad per frame
    s.any_step = step >= 3.14159265358979;
    s.cos_sure_ok = std::cos(step * (1 - 1e-9)), s.cos_sure_fast = std::cos(step * (1 + 1e-9));
  }
  return out;
}

// Whether a transition of T frames keeps every link within its maximum angular speed. Link by
// link, frame by frame, stopping at the first step that is too fast: the curves of
// transition_links followed by a check of all of them, without building them. A step's cosine
// does not depend on the curve's lengths, so the unnormalised curve gives it (to rounding far
// inside StepLimit's margins: the .dgraph of every shared library is unchanged by this).
// A link that turns too fast goes to the front of `order`: it is the likeliest to fail the next
// duration tried too (the answer is the same in any order).
bool within_angular_speeds(const std::array<LinkEnds, kLinks>& ends, int T, double fps,
                           const std::array<StepLimit, kLinks>& limits, std::array<int, kLinks>& order) {
  for (int k = 0; k < kLinks; ++k) {
    const int l = order[k];
    const StepLimit& s = limits[l];
    if (s.any_step) continue;
    const LinkCubic cubic(ends[l], T);
    glm::dvec3 prev = cubic.raw(0, T);
    double prev_len = glm::length(prev);
    for (int f = 0; f < T; ++f) {
      const glm::dvec3 next = cubic.raw(f + 1, T);
      const double next_len = glm::length(next);
      const double c = std::clamp(glm::dot(prev, next) / std::max(1e-12, prev_len * next_len), -1.0, 1.0);
      if (c < s.cos_sure_fast || (c <= s.cos_sure_ok && std::acos(c) * fps > s.limit)) {
        std::rotate(order.begin(), order.begin() + k, order.begin() + k + 1);
        return false;
      }
      prev = next, prev_len = next_len;
    }
  }
  return true;
}

// The duration search over one library: what does not depend on the pair is taken once (the
// step limits at each clip's frame rate, each frame's body frame without its heading), since a
// large build asks for hundreds of thousands of durations.
class DurationSearch {
 public:
  // `many`: durations for many pairs follow, so every frame's heading-free body frame is worth
  // taking ahead (otherwise each is taken when asked).
  DurationSearch(const MotionLibrary& lib, const TransitionLimits& limits, bool many) : lib_(lib), limits_(limits) {
    steps_.reserve(lib.clips.size());
    level_.reserve(lib.clips.size());
    for (const MotionClip& c : lib.clips) {
      steps_.push_back(step_limits(limits.omega, c.fps));
      std::vector<glm::dmat3> level;
      if (many && limits.tilt > 0) {
        level.reserve(c.frames.size());
        for (const BodyFrame& b : c.frames) level.push_back(heading_free(b.R));
      }
      level_.push_back(std::move(level));
    }
  }

  int duration(int64_t a, int64_t b, int tmin, int tmax) const {
    const std::array<double, kLinks>& omega_max = limits_.omega;
    auto [ca, fa] = lib_.locate(a);
    auto [cb, fb] = lib_.locate(b);
    const MotionClip &A = lib_.clips[ca], &B = lib_.clips[cb];
    const double fps = A.fps;
    // Lower bound: every link must turn through its angular distance at no more than its maximum.
    // A link whose bound on that (angle_bound) stays under the need so far cannot raise it, so its
    // arc cosine is not taken: most transitions are as short as they may be.
    double need = tmin;
    std::array<double, kLinks> link_need;
    std::array<double, kLinks> cosines;
    for (int l = 0; l < kLinks; ++l) {
      cosines[l] = cosine(A.links[fa][l], B.links[fb][l]);
      link_need[l] = angle_bound(cosines[l]) * fps / omega_max[l];
    }
    for (int l = 0; l < kLinks; ++l)
      if (link_need[l] > need) need = std::max(need, std::acos(cosines[l]) * fps / omega_max[l]);
    // The link that must turn furthest for its speed is checked first: a duration that is too
    // short fails there soonest (the answer is the same in any order; within_angular_speeds
    // moves a link that fails to the front).
    std::array<int, kLinks> order;
    for (int l = 0; l < kLinks; ++l) order[l] = l;
    std::swap(order[0], order[std::max_element(link_need.begin(), link_need.end()) - link_need.begin()]);
    // The links are in the body frame, which the transition turns too: a 55-degree change of lean
    // in 5 frames sweeps the feet half a metre per frame however slowly the links turn.
    if (limits_.tilt > 0 && !A.frames.empty() && !B.frames.empty())
      need = std::max(need, tilt_need(ca, fa, cb, fb, fps, need));
    // The root's height follows a cubic from the one end to the other: rising from a crouch into a
    // jump in four frames throws the whole body upwards faster than any clip does.
    if (limits_.rise > 0 && !A.frames.empty() && !B.frames.empty())
      need = std::max(need, 1.5 * std::abs(B.frames[fb].t.y - A.frames[fa].t.y) * fps / limits_.rise);
    std::array<LinkEnds, kLinks> ends;
    for (int l = 0; l < kLinks; ++l) ends[l] = link_ends(A, fa, B, fb, l);
    for (int T = std::max(tmin, static_cast<int>(std::ceil(need))); T <= tmax; ++T)
      if (within_angular_speeds(ends, T, fps, steps_[ca], order)) return T;
    return 0;
  }

 private:
  // What the change of lean needs (frames), or at most `need` where it cannot need more (the arc
  // cosine is then not taken).
  double tilt_need(int ca, int fa, int cb, int fb, double fps, double need) const {
    const double c = level_[ca].empty() || level_[cb].empty()
                         ? tilt_cosine_between_heading_free(heading_free(lib_.clips[ca].frames[fa].R),
                                                            heading_free(lib_.clips[cb].frames[fb].R))
                         : tilt_cosine_between_heading_free(level_[ca][fa], level_[cb][fb]);
    const auto frames_for = [&](double angle) { return 1.5 * angle * fps / limits_.tilt; };
    return frames_for(angle_bound(c)) <= need ? need : frames_for(std::acos(c));
  }

  const MotionLibrary& lib_;
  const TransitionLimits& limits_;
  std::vector<std::array<StepLimit, kLinks>> steps_;  // per clip
  std::vector<std::vector<glm::dmat3>> level_;        // per clip and frame: heading_free(R)
};

}  // namespace

std::vector<std::array<glm::dvec3, kLinks>> transition_links(const MotionLibrary& lib, int64_t a, int64_t b, int T) {
  auto [ca, fa] = lib.locate(a);
  auto [cb, fb] = lib.locate(b);
  std::vector<std::array<glm::dvec3, kLinks>> out(T + 1);
  for (int l = 0; l < kLinks; ++l) {
    const LinkCubic cubic(link_ends(lib.clips[ca], static_cast<int>(fa), lib.clips[cb], static_cast<int>(fb), l), T);
    for (int f = 0; f <= T; ++f) out[f][l] = cubic.at(f, T);
  }
  return out;
}

int transition_duration(const MotionLibrary& lib, int64_t a, int64_t b, const TransitionLimits& limits, int tmin,
                        int tmax) {
  return DurationSearch(lib, limits, false).duration(a, b, tmin, tmax);
}

bool stance_holds(const MotionLibrary& lib, int64_t a, int64_t b, double tolerance) {
  auto stance = [&](int64_t g, glm::dvec3& v) {
    auto [c, f] = lib.locate(g);
    const MotionClip& clip = lib.clips[c];
    for (int foot = 0; foot < 2; ++foot)
      if (clip.contacts[foot].size() <= static_cast<size_t>(f) || !clip.contacts[foot][f]) return false;
    const Pose& p = clip.poses[f];
    v = yaw_matrix(-yaw_of(clip.frames[f].R)) * (p[kRAnkle] - p[kLAnkle]);
    v.y = 0;
    return true;
  };
  glm::dvec3 va, vb;
  if (!stance(a, va) || !stance(b, vb)) return true;
  const double h = 0.5 * (lib.clips[lib.locate(a).first].body_height + lib.clips[lib.locate(b).first].body_height);
  return glm::length(va - vb) <= tolerance * h;
}

std::vector<Transition> feasible_transitions(const MotionLibrary& lib, RowTopK& candidates,
                                             const TransitionLimits& limits, double stance_tolerance,
                                             int max_out, int tmin, int tmax, int64_t* too_fast, int64_t* stance_mismatch) {
  // Per source frame, the candidates in order until max_out are feasible: the kept set is the one
  // that computing every duration and keeping the max_out most similar feasible ones would give.
  // Two passes over the rows, so that the result is allocated once at its size: the durations of
  // each row's examined candidates (2 bytes each), then the feasible ones written in place.
  const int64_t n = candidates.frames();
  const int width = 2 * max_out;
  std::vector<uint16_t> duration(static_cast<size_t>(n) * width, 0);
  std::vector<uint64_t> begin(static_cast<size_t>(n) + 1, 0);  // where each row's feasible ones go
  int64_t slow = 0, mismatched = 0;
  const DurationSearch search(lib, limits, true);
#pragma omp parallel reduction(+ : slow, mismatched)
  {
    std::vector<Transition> c(static_cast<size_t>(width));
#pragma omp for schedule(dynamic, 256)
    for (int64_t f = 0; f < n; ++f) {
      const int m = candidates.best(f, width, c.data());
      uint16_t* d = duration.data() + f * width;
      uint32_t found = 0;
      for (int i = 0; i < m && found < static_cast<uint32_t>(max_out); ++i) {
        if (!stance_holds(lib, c[i].from, c[i].to, stance_tolerance)) {
          ++mismatched;
          continue;
        }
        d[i] = static_cast<uint16_t>(search.duration(c[i].from, c[i].to, tmin, tmax));
        if (d[i]) ++found;
        else ++slow;
      }
      begin[f + 1] = found;
    }
  }
  for (int64_t f = 0; f < n; ++f) begin[f + 1] += begin[f];
  std::vector<Transition> feasible(begin[n]);
#pragma omp parallel
  {
    std::vector<Transition> c(static_cast<size_t>(width));
#pragma omp for schedule(dynamic, 256)
    for (int64_t f = 0; f < n; ++f) {
      const int m = candidates.best(f, width, c.data());
      const uint16_t* d = duration.data() + f * width;
      uint64_t w = begin[f];
      for (int i = 0; i < m; ++i)
        if (d[i]) feasible[w++] = {c[i].from, c[i].to, d[i], c[i].similarity};
    }
  }
  if (too_fast) *too_fast = slow;
  if (stance_mismatch) *stance_mismatch = mismatched;
  return feasible;
}

}  // namespace dg
