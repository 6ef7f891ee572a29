#include "host/graph/transitions.h"

#include <algorithm>
#include <cmath>

#include "host/util/signal.h"

namespace dg {

namespace {
double angle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(a, b) / std::max(1e-12, glm::length(a) * glm::length(b)), -1.0, 1.0));
}
}  // namespace

void keep_top_k(std::vector<Transition>& c, int k) {
  std::sort(c.begin(), c.end(), [](const Transition& a, const Transition& b) {
    if (a.from != b.from) return a.from < b.from;
    if (a.similarity != b.similarity) return a.similarity > b.similarity;
    return a.to < b.to;
  });
  size_t w = 0;
  for (size_t i = 0; i < c.size();) {
    size_t j = i;
    while (j < c.size() && c[j].from == c[i].from) ++j;
    for (size_t u = i; u < std::min(j, i + static_cast<size_t>(k)); ++u) c[w++] = c[u];
    i = j;
  }
  c.resize(w);
}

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

// Eq. 10's cubic for one link between frames a and b over T frames: v(f) = c3 f^3 + c2 f^2 + da f + va.
struct LinkCubic {
  glm::dvec3 va, vb, da, c3, c2;
  LinkCubic(const MotionClip& A, int fa, const MotionClip& B, int fb, int l, int T) {
    va = A.links[fa][l], vb = B.links[fb][l];
    da = link_velocity(A, fa, l);
    const glm::dvec3 db = link_velocity(B, fb, l);
    const double Td = T;  // f in frames
    c3 = (Td * (db - da) - 2.0 * (vb - va - da * Td)) / (Td * Td * Td);
    c2 = (-Td * (db - da) + 3.0 * (vb - va - da * Td)) / (Td * Td);
  }
  glm::dvec3 at(int f, int T) const {
    const double x = f;
    glm::dvec3 v = x * x * x * c3 + x * x * c2 + x * da + va;
    const double len = glm::length(v);
    return len > 1e-9 ? v / len : (f * 2 < T ? va : vb);
  }
};

// Whether a transition of T frames keeps every link within its maximum angular speed. Link by
// link, frame by frame, stopping at the first step that is too fast: the same curve values and
// comparisons as transition_links followed by a check of all of them, without building them.
// The acos is taken only near the limit: a step whose cosine is clearly above or below the limit's
// (by far more than acos's own rounding) is decided by the cosine, with the same answer.
bool within_angular_speeds(const MotionClip& A, int fa, const MotionClip& B, int fb, int T, double fps,
                           const std::array<double, kLinks>& omega_max, const std::array<int, kLinks>& order) {
  for (int l : order) {
    const double limit = omega_max[l] * 1.0000001;  // rad/s
    const double step = limit / fps;                // rad per frame
    const bool any_step = step >= 3.14159265358979;  // every angle is within it
    const double cos_sure_ok = std::cos(step * (1 - 1e-9)), cos_sure_fast = std::cos(step * (1 + 1e-9));
    const LinkCubic cubic(A, fa, B, fb, l, T);
    glm::dvec3 prev = cubic.at(0, T);
    for (int f = 0; f < T && !any_step; ++f) {
      const glm::dvec3 next = cubic.at(f + 1, T);
      const double c = std::clamp(glm::dot(prev, next) / std::max(1e-12, glm::length(prev) * glm::length(next)), -1.0, 1.0);
      if (c < cos_sure_fast) return false;
      if (c <= cos_sure_ok && std::acos(c) * fps > limit) return false;
      prev = next;
    }
  }
  return true;
}

}  // namespace

std::vector<std::array<glm::dvec3, kLinks>> transition_links(const MotionLibrary& lib, int64_t a, int64_t b, int T) {
  auto [ca, fa] = lib.locate(a);
  auto [cb, fb] = lib.locate(b);
  std::vector<std::array<glm::dvec3, kLinks>> out(T + 1);
  for (int l = 0; l < kLinks; ++l) {
    const LinkCubic cubic(lib.clips[ca], static_cast<int>(fa), lib.clips[cb], static_cast<int>(fb), l, T);
    for (int f = 0; f <= T; ++f) out[f][l] = cubic.at(f, T);
  }
  return out;
}

int transition_duration(const MotionLibrary& lib, int64_t a, int64_t b, const TransitionLimits& limits, int tmin,
                        int tmax) {
  const std::array<double, kLinks>& omega_max = limits.omega;
  const double fps = lib.clips[lib.locate(a).first].fps;
  auto [ca, fa] = lib.locate(a);
  auto [cb, fb] = lib.locate(b);
  // Lower bound: every link must turn through its angular distance at no more than its maximum.
  double need = tmin;
  std::array<double, kLinks> link_need;
  for (int l = 0; l < kLinks; ++l) {
    link_need[l] = angle(lib.clips[ca].links[fa][l], lib.clips[cb].links[fb][l]) * fps / omega_max[l];
    need = std::max(need, link_need[l]);
  }
  // The links that must turn furthest for their speed are checked first: a duration that is too
  // short fails there soonest (the answer is the same in any order).
  std::array<int, kLinks> order;
  for (int l = 0; l < kLinks; ++l) order[l] = l;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return link_need[a] > link_need[b] || (link_need[a] == link_need[b] && a < b); });
  // The links are in the body frame, which the transition turns too: a 55-degree change of lean
  // in 5 frames sweeps the feet half a metre per frame however slowly the links turn.
  if (limits.tilt > 0 && !lib.clips[ca].frames.empty() && !lib.clips[cb].frames.empty())
    need = std::max(need, 1.5 * tilt_angle(lib.clips[ca].frames[fa].R, lib.clips[cb].frames[fb].R) * fps / limits.tilt);
  // The root's height follows a cubic from the one end to the other: rising from a crouch into a
  // jump in four frames throws the whole body upwards faster than any clip does.
  if (limits.rise > 0 && !lib.clips[ca].frames.empty() && !lib.clips[cb].frames.empty())
    need = std::max(need, 1.5 * std::abs(lib.clips[cb].frames[fb].t.y - lib.clips[ca].frames[fa].t.y) * fps / limits.rise);
  for (int T = std::max(tmin, static_cast<int>(std::ceil(need))); T <= tmax; ++T)
    if (within_angular_speeds(lib.clips[ca], static_cast<int>(fa), lib.clips[cb], static_cast<int>(fb), T, fps, omega_max, order))
      return T;
  return 0;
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

std::vector<Transition> feasible_transitions(const MotionLibrary& lib, std::vector<Transition> all,
                                             const TransitionLimits& limits, double stance_tolerance,
                                             int max_out, int tmin, int tmax, int64_t* too_fast, int64_t* stance_mismatch) {
  keep_top_k(all, max_out * 2);  // sorted by source frame, then most similar first
  std::vector<size_t> group;     // where each source frame's candidates begin
  for (size_t i = 0; i < all.size(); ++i)
    if (i == 0 || all[i].from != all[i - 1].from) group.push_back(i);
  group.push_back(all.size());
  // Per source frame, the candidates in order until max_out are feasible: the kept set is the one
  // that computing every duration and keeping the max_out most similar feasible ones would give.
  enum : uint8_t { kUnexamined, kFeasible, kTooFast, kApart };
  std::vector<uint8_t> state(all.size(), kUnexamined);
  const size_t groups = group.size() - 1;
#pragma omp parallel for schedule(dynamic, 64)
  for (size_t g = 0; g < groups; ++g) {
    int found = 0;
    for (size_t i = group[g]; i < group[g + 1] && found < max_out; ++i) {
      if (!stance_holds(lib, all[i].from, all[i].to, stance_tolerance)) {
        state[i] = kApart;
        continue;
      }
      all[i].duration = static_cast<uint16_t>(transition_duration(lib, all[i].from, all[i].to, limits, tmin, tmax));
      state[i] = all[i].duration ? kFeasible : kTooFast;
      found += state[i] == kFeasible;
    }
  }
  std::vector<Transition> feasible;
  int64_t slow = 0, mismatched = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    slow += state[i] == kTooFast, mismatched += state[i] == kApart;
    if (state[i] == kFeasible) feasible.push_back(all[i]);
  }
  if (too_fast) *too_fast = slow;
  if (stance_mismatch) *stance_mismatch = mismatched;
  return feasible;
}

}  // namespace dg
