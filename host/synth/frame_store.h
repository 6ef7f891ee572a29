// The dance's frames in a BlockStore (host/util/block_store.h): a three-hour dance's are 174 MB,
// and past --hold-frames-s they go to a temporary file with that many in memory. Every stage
// after the beat snap walks them in order or near the frame it is at.
#pragma once
#include <vector>

#include "host/synth/pose_sequence.h"
#include "host/util/block_store.h"

namespace dg {

using FrameStore = BlockStore<OutputFrame>;

// The limits of a dance at `fps` that keeps hold_s seconds of frames in memory (at least four
// blocks); its frames' errors name them as the dance's frames.
inline FrameStore dance_frame_store(double hold_s, double fps) {
  return FrameStore(BlockLimits::holding(hold_s * fps), "the dance's frames");
}

// The world joint positions of each frame (what the renderer draws), held.
std::vector<Pose> joint_positions(const FrameStore& frames);

}  // namespace dg
