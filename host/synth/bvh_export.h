// The dance as BVH on an input skeleton: each frame's body-model pose is put on the skeleton by
// aiming the joint that drives each link at the link's target (swing only: twist about a link
// stays at the rest pose), with the root's rotation from the body-centre frame.
#pragma once
#include <string>
#include <vector>

#include "host/io/bvh.h"
#include "host/motion/motion.h"
#include "host/synth/frame_store.h"
#include "host/synth/pose_sequence.h"

namespace dg {

BvhClip retarget_to_bvh(const MotionClip& skeleton_source, const FrameStore& frames, double fps);
// Each frame's model joints replaced by where the skeleton, retargeted, puts them (metres, Y up):
// the dance as a viewer of the BVH sees it, with the skeleton's own bone lengths. On a rig of
// other proportions its feet are where the cleanup must hold them.
void play_on_skeleton(const MotionClip& skeleton_source, FrameStore& frames);
// A retargeted dance written as a BVH file, its roots' OFFSET zero: their position channels
// place them, which readers that add the OFFSET to them and readers that do not read alike.
void write_dance_bvh(const std::string& path, const BvhClip& dance);
// The same retargeted and written straight to a BVH file frame by frame, its motion never held
// (a long dance).
void write_retargeted_bvh(const std::string& path, const MotionClip& skeleton_source, const FrameStore& frames,
                          double fps);

}  // namespace dg
