// The pose sequence of a choreography: world poses, and the features along them.
#pragma once
#include <array>
#include <glm/gtc/quaternion.hpp>
#include <vector>

#include "host/synth/synthesis.h"

namespace dg {

struct OutputFrame {
  Pose joints;             // world positions, metres, Y up
  BodyFrame body;
  float mc_stop = 0, mc_intensity = 0;
};
// A frame as the pose sequence makes it: with its link directions (unit, in the body frame), which
// only the beat snap's interpolation reads. The dance holds OutputFrames, 44 % smaller.
struct PosedFrame {
  OutputFrame pose;
  std::array<glm::dvec3, kLinks> links;
};

// World poses of the dance: clip frames placed rigidly (yaw + floor translation) so that each
// transition continues where the previous motion ended, each clip standing on the first clip's
// floor (MotionLibrary::floor_shift); transitions by Eq. 10 for the links and
// the root as the paper says (frontal direction interpolated, destination height and tilt).
// Made in order, a frame at a time: the placement changes only at transitions, so a pass over
// the dance holds the current transition's link directions and nothing else, and any pass can
// make the frames again rather than hold them. `graph` and `choreo` must outlive the stream.
class PoseStream {
 public:
  PoseStream(const MotionGraph& graph, const Choreography& choreo);
  size_t size() const { return n_; }
  size_t made() const { return i_; }  // frames made so far: the next one's index
  const PosedFrame& next();           // the frame made()-1 once it returns; only while made() < size()

 private:
  // A rigid placement on the floor: rotation about Y, then a translation.
  struct Placement {
    double yaw = 0;
    glm::dvec3 shift{0.0};
    glm::dvec3 apply(const glm::dvec3& p) const { return yaw_matrix(yaw) * p + shift; }
    glm::dmat3 rotate(const glm::dmat3& R) const { return yaw_matrix(yaw) * R; }
  };
  void begin_transition();
  const MotionGraph& g_;
  const Choreography& ch_;
  size_t n_ = 0, i_ = 0;
  Placement place_, next_place_;
  // The transition under way: its steps 1..T-1, the k-th next, and what they are made from.
  int transition_ = -1, T_ = 0, k_ = 0;
  const MotionClip *from_ = nullptr, *to_ = nullptr;
  std::vector<std::array<glm::dvec3, kLinks>> links_;
  glm::dvec3 pa_{0.0}, va_{0.0}, pb_{0.0}, vb_{0.0};
  double ya_ = 0, wa_ = 0, wb_ = 0;
  glm::dquat qa_{1, 0, 0, 0}, qb_{1, 0, 0, 0};
  PosedFrame frame_;
};
// The whole pose sequence, held: the poses alone, or with their link directions.
std::vector<OutputFrame> pose_sequence(const MotionGraph& graph, const Choreography& choreo);
std::vector<PosedFrame> posed_sequence(const MotionGraph& graph, const Choreography& choreo);
// Per step 1..T-1 of transition `index`: the skate of its feet as MotionClip::foot_skate measures a
// clip's (the ankles' horizontal speed where they are on the floor, summed, h/s), on the poses
// Eq. 10 gives it, the floor and body height blended from its two clips. A foot labelled in
// contact at either end (contacts_along) is held by the cleanup and not counted.
std::vector<float> transition_skate(const MotionGraph& graph, int32_t index);

}  // namespace dg
