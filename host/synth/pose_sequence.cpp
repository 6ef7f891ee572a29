#include "host/synth/pose_sequence.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/quaternion.hpp>

#include "host/motion/figures.h"
#include "host/motion/foot_contacts.h"

namespace dg {

namespace {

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
    place.shift = glm::dvec3(-t.x, lib.floor_shift(c), -t.z);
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
    next.shift = glm::dvec3(pb_floor.x - rb.x, lib.floor_shift(cb), pb_floor.z - rb.z);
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
      const double yaw = hermite(ya, wa, yb, wb, s, T);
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

std::vector<float> transition_skate(const MotionGraph& g, int32_t index) {
  const Transition& t = g.transitions[index];
  const int T = t.duration;
  auto [ca, fa] = g.library.locate(t.from);
  auto [cb, fb] = g.library.locate(t.to);
  const MotionClip& A = g.library.clips[ca];
  const MotionClip& B = g.library.clips[cb];
  std::vector<float> skate(T > 1 ? T - 1 : 0, 0.0f);
  if (A.frames.size() != A.size() || B.frames.size() != B.size()) return skate;  // features without poses (a toy graph)
  Choreography ch;
  ch.items.push_back({t.from, -1, 0});
  for (int k = 1; k < T; ++k) ch.items.push_back({-1, index, k});
  ch.items.push_back({t.to, -1, 0});
  ch.mc_stop.assign(ch.items.size(), 0.0f);
  ch.mc_intensity.assign(ch.items.size(), 0.0f);
  const std::vector<OutputFrame> poses = pose_sequence(g, ch);
  const FigureParams fig;
  for (int k = 1; k < T; ++k) {
    const double s = double(k) / T;
    const double h = std::max(1e-6, (1 - s) * A.body_height + s * B.body_height);
    for (int foot = 0; foot < 2; ++foot) {
      if (in_contact(A, fa + k, foot) || in_contact(B, fb - T + k, foot)) continue;
      const int ankle = ankle_of(foot);
      const double floor = (1 - s) * (A.ankle_floor[foot] + g.library.floor_shift(ca)) +
                           s * (B.ankle_floor[foot] + g.library.floor_shift(cb));
      if (poses[k].joints[ankle].y > floor + fig.floor_height * h) continue;
      glm::dvec3 d = poses[k + 1].joints[ankle] - poses[k - 1].joints[ankle];
      d.y = 0;
      skate[k - 1] += static_cast<float>(glm::length(d) * A.fps / 2 / h);
    }
  }
  return skate;
}

std::vector<Pose> joint_positions(const std::vector<OutputFrame>& frames) {
  std::vector<Pose> out;
  out.reserve(frames.size());
  for (auto& f : frames) out.push_back(f.joints);
  return out;
}

}  // namespace dg
