#include "host/synth/pose_sequence.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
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

PoseStream::PoseStream(const MotionGraph& g, const Choreography& ch) : g_(g), ch_(ch), n_(ch.items.size()) {
  if (n_ == 0) return;
  // Start: the first clip frame placed at the origin, facing +Z.
  auto [c, f] = g_.library.locate(ch_.items[0].frame);
  const BodyFrame& b = g_.library.clips[c].frames[f];
  place_.yaw = -yaw_of(b.R);
  const glm::dvec3 t = yaw_matrix(place_.yaw) * b.t;
  place_.shift = glm::dvec3(-t.x, g_.library.floor_shift(c), -t.z);
}

// A transition: items i .. i+T-2 are its steps; the destination frame follows.
void PoseStream::begin_transition() {
  const auto& lib = g_.library;
  transition_ = ch_.items[i_].transition;
  const Transition& t = g_.transitions[transition_];
  T_ = t.duration;
  if (T_ < 2) throw std::logic_error("pose sequence: a transition of fewer than two frames has no steps");
  k_ = 1;
  auto [ca, fa] = lib.locate(t.from);
  auto [cb, fb] = lib.locate(t.to);
  from_ = &lib.clips[ca], to_ = &lib.clips[cb];
  const MotionClip &A = *from_, &B = *to_;
  // World state at the source frame, under the current placement.
  const glm::dmat3 Ra = place_.rotate(A.frames[fa].R);
  pa_ = place_.apply(A.frames[fa].t);
  va_ = yaw_matrix(place_.yaw) * root_velocity(A, fa);
  ya_ = yaw_of(Ra), wa_ = yaw_rate(A, fa);
  // The destination is placed so that its frontal direction continues the source's and its
  // floor position continues the source's motion over the transition.
  next_place_.yaw = wrap(ya_ - yaw_of(B.frames[fb].R));
  vb_ = yaw_matrix(next_place_.yaw) * root_velocity(B, fb);
  wb_ = yaw_rate(B, fb);
  const glm::dvec3 pb_floor = pa_ + 0.5 * (va_ + vb_) * double(T_);
  const glm::dvec3 rb = yaw_matrix(next_place_.yaw) * B.frames[fb].t;
  next_place_.shift = glm::dvec3(pb_floor.x - rb.x, lib.floor_shift(cb), pb_floor.z - rb.z);
  const glm::dmat3 Rb = next_place_.rotate(B.frames[fb].R);
  pb_ = next_place_.apply(B.frames[fb].t);
  // Tilt (yaw removed) of both ends, interpolated on the rotation group; the destination's yaw is
  // the source's by construction.
  qa_ = glm::quat_cast(yaw_matrix(-ya_) * Ra);
  qb_ = glm::quat_cast(yaw_matrix(-ya_) * Rb);
  links_ = transition_links(lib, t.from, t.to, T_);
}

const PosedFrame& PoseStream::next() {
  const auto& lib = g_.library;
  const PlayItem& it = ch_.items[i_];
  OutputFrame& o = frame_.pose;
  o.mc_stop = ch_.mc_stop[i_];
  o.mc_intensity = ch_.mc_intensity[i_];
  if (transition_ < 0 && it.frame >= 0) {
    auto [c, f] = lib.locate(it.frame);
    const MotionClip& clip = lib.clips[c];
    o.body.R = place_.rotate(clip.frames[f].R);
    o.body.t = place_.apply(clip.frames[f].t);
    frame_.links = clip.links[f];
    o.joints = rebuild(o.body, frame_.links, clip.lengths);
    ++i_;
    return frame_;
  }
  if (transition_ < 0) begin_transition();
  const double s = double(k_) / T_;
  const double w = s * s * (3 - 2 * s);
  const double yaw = hermite(ya_, wa_, ya_, wb_, s, T_);
  const glm::dquat q = glm::slerp(qa_, qb_, w);
  o.body.R = yaw_matrix(yaw) * glm::mat3_cast(q);
  for (int a = 0; a < 3; ++a) o.body.t[a] = hermite(pa_[a], va_[a], pb_[a], vb_[a], s, T_);
  frame_.links = links_[k_];
  std::array<double, kLinks> len;
  for (int l = 0; l < kLinks; ++l) len[l] = (1 - s) * from_->lengths[l] + s * to_->lengths[l];
  o.joints = rebuild(o.body, frame_.links, len);
  ++k_, ++i_;
  if (k_ >= T_ || i_ >= n_) place_ = next_place_, transition_ = -1;
  return frame_;
}

std::vector<OutputFrame> pose_sequence(const MotionGraph& g, const Choreography& ch) {
  PoseStream poses(g, ch);
  std::vector<OutputFrame> out;
  out.reserve(poses.size());
  while (poses.made() < poses.size()) out.push_back(poses.next().pose);
  return out;
}

std::vector<PosedFrame> posed_sequence(const MotionGraph& g, const Choreography& ch) {
  PoseStream poses(g, ch);
  std::vector<PosedFrame> out;
  out.reserve(poses.size());
  while (poses.made() < poses.size()) out.push_back(poses.next());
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
  ch.mc_stop.resize(ch.items.size());
  ch.mc_intensity.resize(ch.items.size());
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

}  // namespace dg
