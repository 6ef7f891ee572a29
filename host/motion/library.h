// A motion library: the clips of a graph build, one global frame index over all of them.
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "host/motion/motion.h"

namespace dg {

struct MotionLibrary {
  std::vector<MotionClip> clips;
  std::vector<int64_t> offset;  // global index of each clip's first frame
  int64_t frames() const { return offset.empty() ? 0 : offset.back() + clips.back().size(); }
  void index();  // fills offset
  std::pair<int, int> locate(int64_t global) const;  // (clip, frame)
  std::vector<int> clip_of_frames() const;           // the clip of every global frame
  // The vertical shift that stands a clip, in a dance, where the dance's skeleton (the first
  // clip's: the dance is put on it) stands, metres. Each clip is on its own ground already (its
  // lowest foot joint's floor at y = 0, stand_on_the_ground), but a toe is a noisy ground: the
  // 15 CMU 005 clips' ankle floors (MotionClip::ankle_floor, the mean of the two feet) still lie
  // 3.6 cm apart above it, and a dance mixing them sank its feet into one clip's floor and
  // hovered over another's. Ankles are what the cleanup plants, so ankles are aligned.
  double floor_shift(int clip) const;
};

// Link direction derivative at a frame of a clip (per frame; one-sided at the ends).
glm::dvec3 link_velocity(const MotionClip& c, int frame, int link);

}  // namespace dg
