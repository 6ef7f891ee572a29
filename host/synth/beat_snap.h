// Beat snapping: the search (Eq. 11) chooses paths whose hand stops fall near the beats, within
// Eq. 1's tolerance sigma1; this moves them onto the beats. A monotone, piecewise-linear time warp
// of the dance carries each chosen keyframe to its nearest beat, as Kim, Park and Shin (2003,
// "Rhythmic-motion synthesis based on motion-beat analysis") time-warp motion beats onto music
// beats. The playback speed stays within 1/(1+rate) .. 1+rate of the capture's, so the motion's
// character is kept, and the warp starts and ends on the unwarped dance, which keeps its length.
#pragma once
#include <array>
#include <vector>

#include "host/motion/foot_contacts.h"
#include "host/synth/frame_store.h"
#include "host/synth/pose_sequence.h"

namespace dg {

struct BeatSnap {
  // For each output frame, the frame of the unwarped dance it shows (fractional, non-decreasing).
  // With the play list's limits (a value per output frame, as FrameCurve).
  BlockStore<double> source;
  // The warp's anchors in order: {output frame, unwarped frame}; the first and last are the dance's
  // ends, the others a keyframe of the unwarped dance and the beat it lands on.
  std::vector<std::array<double, 2>> anchors;
  int keyframes = 0;        // hand stops along the clip frames of the dance
  int snapped = 0;          // of them, moved onto a beat
  double max_rate = 1;      // the largest playback-speed factor, either way (>= 1)
  bool identity() const { return snapped == 0; }
};

// The warp of the pose sequence of `choreo` at its fps: the clip keyframes the choreography plays,
// each within `reach` seconds of a beat, are anchored on it. The anchors are the set of greatest
// total stop strength x ASC_beat whose consecutive pairs keep the speed within the rate; then an
// anchor goes wherever a speed-up would drive the root faster than `root_speed_limit` (h/s of the
// dance's own body height). The unwarped dance's root and height come from a pass of PoseStream,
// which holds no frames.
BeatSnap beat_snap(const MotionGraph& graph, const Choreography& choreo, const std::vector<double>& beats,
                   const std::vector<double>& asc_beat, double reach, double rate, double root_speed_limit);
// The root-speed limit of a warp: the fastest the library's root moves (its fastest clip's
// 99.9th-percentile root speed, h/s), as the transitions keep within the data's angular speeds.
double library_root_speed_limit(const MotionLibrary& library);

// The dance as the warp plays it: each output frame interpolated between the two frames of the
// unwarped dance around its source (root linearly, orientation by slerp, link directions
// normalised, link lengths linearly, joints rebuilt from them).
std::vector<OutputFrame> warp_frames(const std::vector<PosedFrame>& frames, const BeatSnap& snap);
// The same, the same bytes, from the frames as `poses` makes them: the warp's source never goes
// back, and moves on at most one frame between two it blends, so two frames are held, not the
// unwarped dance with its link directions; appended to `out`.
FrameStore warp_frames(PoseStream poses, const BeatSnap& snap, FrameStore out = FrameStore());
// A per-frame feature, interpolated; contact labels, from the nearest source frame.
// The feature's own limits hold the result.
FrameCurve warp_feature(const FrameCurve& feature, const BeatSnap& snap);
FootContacts warp_contacts(const FootContacts& contacts, const BeatSnap& snap);

}  // namespace dg
