// The pose sequence of a choreography: world poses, and the features along them.
#pragma once
#include <array>
#include <vector>

#include "host/synth/synthesis.h"

namespace dg {

struct OutputFrame {
  Pose joints;             // world positions, metres, Y up
  BodyFrame body;
  std::array<glm::dvec3, kLinks> links;
  float mc_stop = 0, mc_intensity = 0;
};

// World poses of the dance: clip frames placed rigidly (yaw + floor translation) so that each
// transition continues where the previous motion ended, each clip standing on the first clip's
// floor (MotionLibrary::floor_shift); transitions by Eq. 10 for the links and
// the root as the paper says (frontal direction interpolated, destination height and tilt).
std::vector<OutputFrame> pose_sequence(const MotionGraph& graph, const Choreography& choreo);
// Per step 1..T-1 of transition `index`: the skate of its feet as MotionClip::foot_skate measures a
// clip's (the ankles' horizontal speed where they are on the floor, summed, h/s), on the poses
// Eq. 10 gives it, the floor and body height blended from its two clips. A foot labelled in
// contact at either end (contacts_along) is held by the cleanup and not counted.
std::vector<float> transition_skate(const MotionGraph& graph, int32_t index);
// The world joint positions of each frame (what the renderer draws).
std::vector<Pose> joint_positions(const std::vector<OutputFrame>& frames);

}  // namespace dg
