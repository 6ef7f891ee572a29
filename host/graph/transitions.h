// Transitions of the motion graph: candidate pairs (Eq. 9), the cubic transition motion (Eq. 10)
// and its duration, the shortest that keeps every link within the data's angular speeds.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "host/motion/library.h"

namespace dg {

// A pair of frames joined by a transition: first a candidate of the similarity pass (duration 0),
// then, once Eq. 10 gives it a feasible duration, an edge of the graph.
struct Transition {
  uint32_t from = 0, to = 0;  // global frame indices
  uint16_t duration = 0;      // frames of the cubic transition (T of Eq. 10); 0: not yet known
  float similarity = 0;       // Eq. 9
};

// The `percentile` of each link's angular speed over the library (rad/s), at least 0.5 rad/s so
// that a still library can still move.
std::array<double, kLinks> max_angular_speeds(const MotionLibrary& lib, double percentile);
// The same for the body frame's tilt (tilt_angle() of body_model.h between frames), rad/s.
double max_tilt_speed(const MotionLibrary& lib, double percentile);
// The same for the root's vertical speed, m/s (at least 0.1 m/s).
double max_rise_speed(const MotionLibrary& lib, double percentile);

// How fast a transition may move: the data's maxima at one percentile.
struct TransitionLimits {
  std::array<double, kLinks> omega{};  // rad/s per link
  double tilt = 0;                     // rad/s: the body frame's tilt
  double rise = 0;                     // m/s: the root's height
};
TransitionLimits transition_limits(const MotionLibrary& lib, double percentile);

// Eq. 10 transition motion: link directions for f = 0..T (renormalised), from frame a to b.
std::vector<std::array<glm::dvec3, kLinks>> transition_links(const MotionLibrary& lib, int64_t a, int64_t b, int T);
// The smallest duration in [tmin, tmax] frames whose angular speeds stay within limits.omega, whose
// body tilt (blended by a smoothstep, at most 1.5 x its mean rate) within limits.tilt, and whose
// change of root height (a cubic, at most 1.5 x its mean rate) within limits.rise; or 0.
int transition_duration(const MotionLibrary& lib, int64_t a, int64_t b, const TransitionLimits& limits, int tmin,
                        int tmax);

// Whether the feet can stay planted through a transition from a to b: where both feet are planted
// at both ends, the horizontal vector from one to the other, in the body's heading, differs by at
// most `tolerance` body heights. Eq. 10 turns the legs from the one stance to the other, and no
// placement of the root keeps two planted feet still while they swap places.
bool stance_holds(const MotionLibrary& lib, int64_t a, int64_t b, double tolerance);

class RowTopK;
// The candidates' durations (Eq. 10 and the angular-speed limit): of each source frame's
// 2 x max_out most similar, the max_out most similar feasible ones, examined most similar first
// until max_out are found, by source frame. Of the candidates examined, `too_fast` counts those
// with no feasible duration, `stance_mismatch` those whose planted feet cannot hold (stance_holds).
// The candidates stay in their rows (8 bytes each): a million frames' 24 million as one list of
// transitions were 384 MB beside the rows.
std::vector<Transition> feasible_transitions(const MotionLibrary& lib, RowTopK& candidates,
                                             const TransitionLimits& limits, double stance_tolerance, int max_out, int tmin, int tmax,
                                             int64_t* too_fast, int64_t* stance_mismatch);

}  // namespace dg
