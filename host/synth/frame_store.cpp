#include "host/synth/frame_store.h"

namespace dg {

std::vector<Pose> joint_positions(const FrameStore& frames) {
  std::vector<Pose> out;
  out.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) out.push_back(frames[i].joints);
  return out;
}

}  // namespace dg
