// Footplant cleanup after Kovar, Schreiner and Gleicher 2002 ("Footskate cleanup for motion
// capture editing"): each contact's foot is held at one world position (the mean of its
// horizontal positions, at the lowest height it reaches in the contact), each leg is solved with
// analytic two-bone IK (hip, knee, ankle) in the knee's own swivel plane, the pelvis is lowered
// by the least amount that lets a leg reach, and the corrections blend in and out over
// foot-blend at each contact's ends, within the gaps between a foot's contacts. No ankle goes
// below the ground its foot rests on (the 10th-percentile height of its planted frames, less
// 5 mm), nor is a contact held under it. Thigh and shin lengths are those the pose had before.
#pragma once
#include <vector>

#include "host/motion/foot_contacts.h"
#include "host/synth/frame_store.h"
#include "host/synth/pose_sequence.h"
#include "host/util/params.h"

namespace dg {

struct FootplantParams {
  bool no_foot_cleanup = false;
  double foot_blend = 0.3;   // s
  double foot_max_shift = 0.2;   // h
  double foot_floor_height = 0.05;  // h
  double foot_max_correction = 0.15;  // h
  double foot_carry_root = 1.5;  // h/s
  // The sharpest an ankle may turn, metres per frame^2 (0: no limit): a blend lengthens where
  // catching its foot up within foot-blend would turn it sharper. The dance sets it from its
  // library (the largest clip's 99.9th-percentile ankle acceleration), as Eq. 10's transitions
  // keep within the data's angular speeds.
  double ankle_accel_limit = 0;
  static const std::vector<ParamDecl<FootplantParams>>& params();
};

struct FootplantReport {
  int contacts = 0;               // contacts (pieces of them) held
  double max_correction_m = 0;    // the largest move of an ankle
  double max_root_drop_m = 0;     // the most the pelvis was lowered
  // Per foot and frame: 1 where the ankle was held at one spot (inside a held piece, within
  // foot-max-correction, and no other piece's blend on it): between a contact's blends.
  FootContacts planted;
};

// The contact labels along a dance: a clip frame's own, and on a transition frame a contact
// where either of its ends is planted (Eq. 10 blends the two); the cleanup holds a label only
// where the dance's ankle is near its floor, which drops it where the blend lifts that foot.
// Labels where both ends agree left the feet of a transition between a stance and a step
// unheld: over the GTZAN dances (seeds 1-3) the foot slide went from 0.11 to 0.18 h/s (worst
// 0.20 to 0.32) and the ankles' 99.9th-percentile acceleration from 115 to 121 h/s^2.
FootContacts contacts_along(const MotionGraph& graph, const Choreography& choreo);

FootplantReport clean_footplants(FrameStore& frames, const FootContacts& contacts, double fps,
                                 const FootplantParams& params);

// Two-bone IK on one leg of `pose`: the knee and ankle (and the toe, moved with the ankle) so that
// the ankle reaches `target` from the pose's hip, with the thigh and shin lengths and the knee's
// swivel direction of `reference` (the pose before the correction). Out of reach, the leg is
// fully extended towards the target.
void solve_leg(Pose& pose, const Pose& reference, int foot, const glm::dvec3& target);

}  // namespace dg
