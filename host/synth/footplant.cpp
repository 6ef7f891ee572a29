#include "host/synth/footplant.h"

#include <algorithm>
#include <cmath>

#include "host/util/series.h"
#include "host/util/signal.h"

namespace dg {

const std::vector<ParamDecl<FootplantParams>>& FootplantParams::params() {
  static const std::vector<ParamDecl<FootplantParams>> table = {
      {"no-foot-cleanup", "", 0, 0, &FootplantParams::no_foot_cleanup, "leave the feet as the graph plays them (to compare)"},
      {"foot-blend", "s", 0.0, 2.0, &FootplantParams::foot_blend, "the corrections blend in and out over this at each contact's ends, within the gaps to the foot's neighbouring contacts (0.15 s: the GTZAN dances' ankles turned sharper, 108 against 104 h/s^2 at the 99.9th percentile, PFC 0.35 against 0.26)"},
      {"foot-floor-height", "h", 0.0, 1.0, &FootplantParams::foot_floor_height,
       "a contact label holds only where the dance's ankle is within this of its floor (its 2nd-percentile height)"},
      {"foot-max-correction", "h", 0.0, 2.0, &FootplantParams::foot_max_correction,
       "a hold that would move the ankle further than this lets go (fading out by twice it): where a transition sweeps the foot, it is not planted"},
      {"foot-carry-root", "h/s", 0.0, 10.0, &FootplantParams::foot_carry_root,
       "the root travels over a planted foot; the corrected root moves at most this fast, or as fast as before (0: off)"},
      {"foot-max-shift", "h", 0.0, 1.0, &FootplantParams::foot_max_shift,
       "a contact whose foot wanders further than this (across a transition) is held as two, blended (holding one spot would stretch the leg)"},
  };
  return table;
}

FootContacts contacts_along(const MotionGraph& g, const Choreography& ch) {
  FootContacts out;
  const size_t n = ch.items.size();
  auto label = [&](int clip, int64_t f, int foot) { return in_contact(g.library.clips[clip], f, foot); };
  for (int foot = 0; foot < 2; ++foot) {
    out[foot] = BlockStore<uint8_t>(ch.items.limits(), "the dance's foot contacts");
    out[foot].assign(n, 0);
    for (size_t i = 0; i < n; ++i) {
      const PlayItem& it = ch.items[i];
      if (it.frame >= 0) {
        auto [clip, f] = g.library.locate(it.frame);
        out[foot][i] = label(clip, f, foot);
      } else {
        const Transition& t = g.transitions[it.transition];
        auto [ca, fa] = g.library.locate(t.from);
        auto [cb, fb] = g.library.locate(t.to);
        out[foot][i] = label(ca, fa + it.step, foot) || label(cb, fb - t.duration + it.step, foot);
      }
    }
  }
  return out;
}

void solve_leg(Pose& pose, const Pose& ref, int foot, const glm::dvec3& target) {
  const int thigh = thigh_of(foot), knee = knee_of(foot), ankle = ankle_of(foot), toe = toe_of(foot);
  const glm::dvec3 H0 = ref[thigh], K0 = ref[knee], A0 = ref[ankle];
  const double l1 = glm::length(K0 - H0), l2 = glm::length(A0 - K0);
  const glm::dvec3 H = pose[thigh];
  const glm::dvec3 d = target - H;
  const double D = glm::length(d);
  if (D < 1e-9 || l1 < 1e-9 || l2 < 1e-9) return;
  const glm::dvec3 u = d / D;
  const double Dc = std::clamp(D, std::abs(l1 - l2) + 1e-9, (l1 + l2) * (1 - 1e-6));
  // The swivel direction: where the knee points off the hip-ankle line in the reference pose.
  const glm::dvec3 a0 = A0 - H0;
  const double la0 = glm::length(a0);
  glm::dvec3 pole = K0 - H0;
  if (la0 > 1e-9) pole -= glm::dot(pole, a0 / la0) * (a0 / la0);
  pole -= glm::dot(pole, u) * u;
  if (glm::length(pole) < 1e-9) {  // a straight leg: bend the knee forward of the body
    const glm::dvec3 fwd = glm::cross(ref[kRThigh] - ref[kLThigh], glm::dvec3(0, 1, 0));
    pole = fwd - glm::dot(fwd, u) * u;
    if (glm::length(pole) < 1e-9) return;
  }
  pole = glm::normalize(pole);
  const double along = (l1 * l1 - l2 * l2 + Dc * Dc) / (2 * Dc);
  const double perp = std::sqrt(std::max(0.0, l1 * l1 - along * along));
  const glm::dvec3 A = H + Dc * u;
  pose[knee] = H + along * u + perp * pole;
  pose[toe] = ref[toe] + (A - ref[ankle]);
  pose[ankle] = A;
}

namespace {

// Splits a contact where its foot wanders more than `max_shift` (m, horizontally) from where the
// piece began: across a transition the two ends' feet need not stand in one place, and holding
// one spot would stretch the leg. Each piece is held at the mean of its horizontal positions.
std::vector<ContactRun> held_pieces(const FrameStore& frames, const ContactRun& r, double max_shift) {
  std::vector<ContactRun> pieces;
  const int ankle = ankle_of(r.foot);
  int64_t begin = r.begin;
  for (int64_t f = r.begin; f <= r.end; ++f) {
    const glm::dvec3 d = frames[f].joints[ankle] - frames[begin].joints[ankle];
    if (std::hypot(d.x, d.z) > max_shift) {
      pieces.push_back({r.foot, begin, f - 1});
      begin = f;
    }
  }
  pieces.push_back({r.foot, begin, r.end});
  return pieces;
}

// Per frame and foot: the locks that apply (weight 1 inside a held piece, a raised cosine over
// the blend outside), summed, so that the target moves continuously between neighbouring pieces.
// Across the floor the blend pulls the foot towards where it stands; in height it fades the
// correction of the piece's nearest end, so a lifting foot rises as it does in the source
// instead of being held down to the floor while it swings away.
struct FootLock {
  double weight = 0;
  bool inside = false;          // a held piece holds this frame (not only its blend)
  glm::dvec3 weighted_at{0.0};  // sum of weight x held position (x, z)
  double weighted_lift = 0;     // sum of weight x (held height - the ankle's at the nearest end)
  // Where the ankle goes. On a held frame, a lock that would move it further than `reach` lets go,
  // fading out between reach and twice it (a transition that sweeps the foot far is not a planted
  // foot). Over a blend the pull is at most `reach`: a foot swings onto and off the floor fast, and
  // letting it go there, as its distance from the spot grew within a frame or two, made it jump
  // (over the GTZAN dances the cleanup took the ankles' 99.9th-percentile acceleration from the
  // uncleaned 108 h/s^2 to 168; with the bounded pull, 115; the library's sharpest clip is 82).
  glm::dvec3 target(const glm::dvec3& ankle, double reach) const {
    if (weight <= 0) return ankle;
    const glm::dvec3 to_hold = offset(ankle);
    const double dist = glm::length(to_hold);
    const double hold = reach <= 0 ? 1.0 : inside ? std::clamp(2.0 - dist / reach, 0.0, 1.0) : std::min(1.0, reach / dist);
    return ankle + std::min(1.0, weight) * hold * to_hold;
  }
  // Whether the ankle is held at one spot: one piece alone holds it (no blend of another on it),
  // within reach.
  bool planted(const glm::dvec3& ankle, double reach) const {
    return inside && weight == 1.0 && (reach <= 0 || glm::length(offset(ankle)) <= reach);
  }

 private:
  // The full correction the locks ask for: to the held spots across the floor, the nearest ends'
  // correction in height (weight > 0).
  glm::dvec3 offset(const glm::dvec3& ankle) const {
    glm::dvec3 o = weighted_at / weight - ankle;
    o.y = weighted_lift / weight;
    return o;
  }
};

// The blend at a held piece's end (`end`, the foot leaving it in direction `dir`): foot-blend, or
// longer where catching the foot up over it would turn the ankle sharper than `accel_limit` (m a
// frame^2): a foot held while its source slides catches up with it there. Over a raised cosine of
// L frames, the pull's second difference is at most about (pi x)^2 / 2 times the distance d from
// the spot to the foot's own path plus pi x times the foot's own speed v, x = 1 / (L + 1); the
// least L that keeps that within the limit. At most four times foot-blend.
int blend_length(const FrameStore& frames, int ankle, const glm::dvec3& at, int64_t end, int dir, int blend,
                 double accel_limit) {
  if (accel_limit <= 0 || blend <= 0) return blend;
  const int64_t n = static_cast<int64_t>(frames.size());
  const int64_t next = std::clamp<int64_t>(end + dir, 0, n - 1);
  glm::dvec3 gap = at - frames[end].joints[ankle], step = frames[next].joints[ankle] - frames[end].joints[ankle];
  gap.y = 0, step.y = 0;
  const double d = glm::length(gap), v = glm::length(step), a = accel_limit;
  // (pi^2 d / 2) x^2 + pi v x = a
  const double x = d > 1e-12 ? (-M_PI * v + std::sqrt(M_PI * M_PI * v * v + 2 * M_PI * M_PI * d * a)) / (M_PI * M_PI * d)
                             : (v > 1e-12 ? a / (M_PI * v) : 1.0);
  return std::clamp(static_cast<int>(std::ceil(1 / x)) - 1, blend, 4 * blend);
}

using FootLocks = BlockStore<std::array<FootLock, 2>>;

FootLocks foot_locks(const FrameStore& frames, const FootContacts& contacts, int blend, double max_shift,
                     double accel_limit, const std::array<double, 2>& ground, int& held) {
  const int64_t n = static_cast<int64_t>(frames.size());
  FootLocks locks(frames.limits(), "foot locks");
  locks.append(static_cast<size_t>(n), {});
  std::vector<ContactRun> pieces;
  for (const ContactRun& run : contact_runs(contacts))
    for (const ContactRun& r : held_pieces(frames, run, max_shift)) pieces.push_back(r);
  held = static_cast<int>(pieces.size());
  // A blend stays within the gap to its foot's neighbouring contacts: reaching into one, it
  // would move a foot that is planted there towards another spot. Where two blends span the same
  // gap their raised cosines sum to one, and the foot's target eases from one spot to the next.
  // The pieces of one split contact (no gap) blend into each other, so the target moves on
  // continuously between them.
  // How far piece i's blend may reach on side `dir`: the frames between it and the foot's
  // neighbouring contact; n (no bound) where there is none, or the neighbour is a piece of the
  // same contact.
  auto room = [&](size_t i, int dir) -> int64_t {
    const size_t j = i + dir;
    if (j >= pieces.size() || pieces[j].foot != pieces[i].foot) return n;
    const int64_t g = dir < 0 ? pieces[i].begin - pieces[j].end - 1 : pieces[j].begin - pieces[i].end - 1;
    return g > 0 ? g : n;
  };
  for (size_t i = 0; i < pieces.size(); ++i) {
    const ContactRun& r = pieces[i];
    const int ankle = ankle_of(r.foot);
    glm::dvec3 at(0.0);
    for (int64_t f = r.begin; f <= r.end; ++f) at += frames[f].joints[ankle];
    at /= double(r.end - r.begin + 1);
    // A planted foot rests at the lowest it reaches: at the contact's first frame it is often
    // still settling, and held there it hovered above where the take put it down.
    at.y = frames[r.begin].joints[ankle].y;
    for (int64_t f = r.begin; f <= r.end; ++f) at.y = std::min(at.y, frames[f].joints[ankle].y);
    at.y = std::max(at.y, ground[r.foot]);  // a transition's dip is not where the foot rests
    const int before = static_cast<int>(std::min<int64_t>(room(i, -1), blend_length(frames, ankle, at, r.begin, -1, blend, accel_limit)));
    const int after = static_cast<int>(std::min<int64_t>(room(i, +1), blend_length(frames, ankle, at, r.end, +1, blend, accel_limit)));
    for (int64_t f = std::max<int64_t>(0, r.begin - before); f <= std::min(n - 1, r.end + after); ++f) {
      const int64_t dist = f < r.begin ? r.begin - f : (f > r.end ? f - r.end : 0);
      const int len = f < r.begin ? before : after;
      const double w = dist == 0 ? 1.0 : 0.5 * (1 + std::cos(M_PI * double(dist) / (len + 1)));
      FootLock& lock = locks[f][r.foot];
      lock.weight += w;
      lock.inside |= dist == 0;
      lock.weighted_at += w * at;
      lock.weighted_lift += w * (at.y - frames[std::clamp(f, r.begin, r.end)].joints[ankle].y);
    }
  }
  return locks;
}

// Per foot: the ground its ankle stands on in the dance, the 10th-percentile height over the frames
// labelled planted, less 0.003 h (5 mm: a planted ankle's own jitter in the capture). Eq. 10
// blends link directions, and between two bent-kneed poses the legs straighten and both feet dip
// through the floor (by up to 10 cm on the CMU 005 clips); a planted foot held at such a dip
// stood in the floor for the whole contact. No ankle goes below it.
std::array<double, 2> foot_ground(PoseView poses, const FootContacts& contacts, double h) {
  std::array<double, 2> ground{};
  for (int foot = 0; foot < 2; ++foot) {
    const int ankle = ankle_of(foot);
    const size_t n = std::min(poses.size(), contacts[foot].size());
    const auto& on = contacts[foot];
    const bool planted = std::any_of(on.begin(), on.begin() + static_cast<std::ptrdiff_t>(n), [](uint8_t c) { return c != 0; });
    // Never planted: nothing to stand on.
    ground[foot] = !planted ? -1e30
                            : percentile_of(
                                  [&](const std::function<void(double)>& emit) {
                                    for (size_t f = 0; f < n; ++f)
                                      if (contacts[foot][f]) emit(poses[f][ankle].y);
                                  },
                                  0.1) -
                                  0.003 * h;
  }
  return ground;
}

// The least drop of the pelvis that lets each leg reach its target, eased in and out over twice
// the blend (a raised-cosine dilation: the pelvis must not add speed of its own).
using FootTargets = BlockStore<std::array<glm::dvec3, 2>>;

BlockStore<double> root_drops(const FrameStore& frames, const FootTargets& targets, int blend) {
  const int64_t n = static_cast<int64_t>(frames.size());
  BlockStore<double> need(frames.limits(), "the pelvis's drops");
  need.append(static_cast<size_t>(n), 0.0);
  for (int64_t f = 0; f < n; ++f)
    for (int foot = 0; foot < 2; ++foot) {
      const Pose& p = frames[f].joints;
      const double reach = (glm::length(p[knee_of(foot)] - p[thigh_of(foot)]) + glm::length(p[ankle_of(foot)] - p[knee_of(foot)])) * 0.999;
      const glm::dvec3 d = targets[f][foot] - p[thigh_of(foot)];
      if (glm::length(d) <= reach) continue;
      // Lowering by delta: |d + delta Y| = reach; the smaller root (or the closest approach).
      const double disc = d.y * d.y - glm::dot(d, d) + reach * reach;
      const double delta = disc >= 0 ? -d.y - std::sqrt(disc) : -d.y;
      need[f] = std::max(need[f], std::max(0.0, delta));
    }
  BlockStore<double> drop(frames.limits(), "the pelvis's drops");
  drop.append(static_cast<size_t>(n), 0.0);
  const int ease = 2 * blend;
  for (int64_t f = 0; f < n; ++f) {
    if (need[f] <= 0) continue;
    for (int64_t g = std::max<int64_t>(0, f - ease); g <= std::min(n - 1, f + ease); ++g)
      drop[g] = std::max(drop[g], need[f] * 0.5 * (1 + std::cos(M_PI * double(std::abs(g - f)) / (ease + 1))));
  }
  return drop;
}

// The root's horizontal path carried by the planted feet, before the legs are solved: where a
// foot is held on two consecutive frames, the whole pose moves by minus that foot's horizontal
// step (both feet's mean where both are held), so the stance foot stays where it is and the body
// travels over it, as a walker's does. Eq. 10 turns the links while the root follows its own
// spline, and without this the planted foot skates by the difference. The shift accumulates (the
// camera follows the root). The corrected root moves at most `cap` metres a frame, or as far as it
// did before where that is more, so a transition that swings a labelled leg fast cannot throw it.
void carry_root_with_stance(FrameStore& frames, const FootContacts& held, double cap) {
  const size_t n = frames.size();
  if (n == 0) return;
  glm::dvec3 offset(0.0);
  // Each frame is shifted as soon as its step is known; the steps are between the frames as they
  // came in, so the previous frame's ankles and root are kept as they were.
  std::array<glm::dvec3, 2> last_ankle{frames[0].joints[ankle_of(0)], frames[0].joints[ankle_of(1)]};
  glm::dvec3 last_root = frames[0].body.t;
  for (auto& j : frames[0].joints) j += offset;  // + 0: a -0 becomes +0, as every frame's coordinates do
  frames[0].body.t += offset;
  for (size_t f = 1; f < n; ++f) {
    const std::array<glm::dvec3, 2> ankle{frames[f].joints[ankle_of(0)], frames[f].joints[ankle_of(1)]};
    const glm::dvec3 root = frames[f].body.t;
    glm::dvec3 step(0.0);
    int feet = 0;
    for (int foot = 0; foot < 2; ++foot) {
      if (f >= held[foot].size() || !held[foot][f] || !held[foot][f - 1]) continue;
      glm::dvec3 d = ankle[foot] - last_ankle[foot];
      d.y = 0;
      step += d;
      ++feet;
    }
    if (feet > 0) {
      glm::dvec3 corr = -step / double(feet);
      // The corrected root step stays within max(its own length, cap).
      glm::dvec3 r = root - last_root;
      r.y = 0;
      const double limit = std::max(glm::length(r), cap);
      const double a = glm::dot(corr, corr), b = glm::dot(r, corr), c = glm::dot(r, r) - limit * limit;
      if (a > 0 && a + 2 * b + c > 0) corr *= std::clamp((-b + std::sqrt(std::max(0.0, b * b - a * c))) / a, 0.0, 1.0);
      offset += corr;
    }
    last_ankle = ankle;
    last_root = root;
    for (auto& j : frames[f].joints) j += offset;
    frames[f].body.t += offset;
  }
}

}  // namespace

FootplantReport clean_footplants(FrameStore& frames, const FootContacts& contacts, double fps,
                                 const FootplantParams& p) {
  FootplantReport rep;
  validate_params("foot cleanup", p);
  if (p.no_foot_cleanup || frames.empty()) return rep;
  const int blend = static_cast<int>(std::lround(p.foot_blend * fps));
  // The poses as they come in (read before the stance carry below moves them).
  const PoseView poses(frames, &OutputFrame::joints);
  double h = body_height(poses);
  if (h <= 0) h = 1.7;
  // A label holds only where the dance's own foot is on its floor: a transition may carry a
  // planted label onto a foot that the blend lifts.
  FootContacts held = contacts;
  for (int foot = 0; foot < 2; ++foot) {
    const int ankle = ankle_of(foot);
    const double floor = floor_height(poses, ankle);
    for (size_t f = 0; f < poses.size() && f < held[foot].size(); ++f)
      if (poses[f][ankle].y > floor + p.foot_floor_height * h) held[foot][f] = 0;
  }
  const std::array<double, 2> ground = foot_ground(poses, contacts, h);
  if (p.foot_carry_root > 0) carry_root_with_stance(frames, held, p.foot_carry_root * h / fps);
  const auto locks = foot_locks(frames, held, blend, p.foot_max_shift * h, p.ankle_accel_limit, ground, rep.contacts);
  const int64_t n = static_cast<int64_t>(frames.size());
  // Per frame, in stores with the frames' limits: a long dance's are in a file as its frames are.
  FootTargets targets(frames.limits(), "foot targets");
  targets.append(static_cast<size_t>(n), {});
  BlockStore<uint8_t> below(frames.limits(), "foot targets");
  below.append(static_cast<size_t>(n), 0);
  for (int foot = 0; foot < 2; ++foot) {
    rep.planted[foot] = BlockStore<uint8_t>(frames.limits(), "the dance's planted flags");
    rep.planted[foot].assign(n, 0);
  }
  for (int64_t f = 0; f < n; ++f)
    for (int foot = 0; foot < 2; ++foot) {
      glm::dvec3& t = targets[f][foot];
      t = locks[f][foot].target(frames[f].joints[ankle_of(foot)], p.foot_max_correction * h);
      rep.planted[foot][f] = locks[f][foot].planted(frames[f].joints[ankle_of(foot)], p.foot_max_correction * h);
      if (t.y < ground[foot]) t.y = ground[foot], below[f] = 1;
    }
  const BlockStore<double> drop = root_drops(frames, targets, blend);
  for (int64_t f = 0; f < n; ++f) {
    const bool locked = locks[f][0].weight > 0 || locks[f][1].weight > 0;
    if (!locked && !below[f] && drop[f] <= 0) continue;
    const Pose ref = frames[f].joints;
    Pose& pose = frames[f].joints;
    for (auto& j : pose) j.y -= drop[f];
    for (int foot = 0; foot < 2; ++foot) {
      solve_leg(pose, ref, foot, targets[f][foot]);
      rep.max_correction_m = std::max(rep.max_correction_m, glm::length(pose[ankle_of(foot)] - ref[ankle_of(foot)]));
    }
    rep.max_root_drop_m = std::max(rep.max_root_drop_m, drop[f]);
    frames[f].body = body_frame(pose.data());
  }
  return rep;
}

}  // namespace dg
