// Foot contacts: per frame and foot, whether the foot is planted. A foot is near its floor when
// the lower of its ankle and toe is within contact_height of that joint's floor (its 2nd
// percentile height over the motion), and still when the ankle's horizontal speed is below
// contact_speed; it leaves contact only when it rises above release_height or moves faster
// than release_speed (hysteresis: one noisy frame does not toggle the label). Contacts shorter
// than min_contact are dropped. Heights in body heights h, speeds in h/s.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "host/motion/motion.h"

namespace dg {

enum Foot : int { kLeftFoot = 0, kRightFoot = 1 };
// Per foot, per frame: 1 = planted. In BlockStores: a dance's have its frames' limits.
using FootContacts = std::array<BlockStore<uint8_t>, 2>;

struct FootContactParams {
  double contact_height = 0.03;  // h above the floor to enter a contact (about 5 cm)
  double release_height = 0.05;  // h to leave it
  double contact_speed = 0.3;    // h/s horizontal ankle speed to enter
  double release_speed = 0.6;    // h/s to leave
  double min_contact = 0.1;      // s
};

FootContactParams foot_contact_params(const MotionParams& p);

// A joint's floor: its 2nd-percentile height over the motion, metres (robust to a few frames of
// mocap noise below the floor).
double floor_height(PoseView poses, int joint);
// A joint's horizontal speed at each frame (central differences), metres per second.
std::vector<double> horizontal_speed(PoseView poses, int joint, double fps);
double horizontal_speed_at(PoseView poses, int joint, double fps, size_t f);  // frame f's, of the same

// `h` > 0 measures in that body height; 0 in the motion's own (body_height()).
FootContacts detect_foot_contacts(PoseView poses, double fps, double h = 0,
                                  const FootContactParams& p = FootContactParams{});

// The contacts as runs [begin, end] of frames, per foot.
struct ContactRun {
  int foot = 0;
  int64_t begin = 0, end = 0;  // inclusive
};
std::vector<ContactRun> contact_runs(const FootContacts& contacts);

// Whether a clip's foot is in contact at frame f (clamped to the clip: a transition's steps may
// reach past its ends).
inline bool in_contact(const MotionClip& clip, int64_t f, int foot) {
  const std::vector<uint8_t>& c = clip.contacts[foot];
  return !c.empty() && c[f < 0 ? 0 : (f >= static_cast<int64_t>(c.size()) ? c.size() - 1 : f)] != 0;
}

// The ankle and toe joints of a foot.
inline int ankle_of(int foot) { return foot == kLeftFoot ? kLAnkle : kRAnkle; }
inline int toe_of(int foot) { return foot == kLeftFoot ? kLToe : kRToe; }
inline int thigh_of(int foot) { return foot == kLeftFoot ? kLThigh : kRThigh; }
inline int knee_of(int foot) { return foot == kLeftFoot ? kLKnee : kRKnee; }

}  // namespace dg
