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
  // The vertical shift that stands a clip on the first clip's floor (metres): each take's floor
  // is where its capture was calibrated, and across the 15 CMU 005 clips the ankles' floors
  // (MotionClip::ankle_floor, the mean of the two feet) differ by up to 4 cm, so that a dance
  // mixing them sank its feet into one clip's floor and hovered over another's.
  double floor_shift(int clip) const;
};

// Link direction derivative at a frame of a clip (per frame; one-sided at the ends).
glm::dvec3 link_velocity(const MotionClip& c, int frame, int link);

}  // namespace dg
