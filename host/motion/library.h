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
};

// Link direction derivative at a frame of a clip (per frame; one-sided at the ends).
glm::dvec3 link_velocity(const MotionClip& c, int frame, int link);

}  // namespace dg
