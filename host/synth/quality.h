// How well a dance follows its music: the fraction of music beats with a motion keyframe
// within 50 ms, the Beat Alignment Score of Li et al. 2021 (kinematic beats at local minima of
// the mean joint speed; mean over music beats of exp(-d^2 / 2 sigma^2), sigma = 50 ms), and the
// correlation of MC_intensity with ASC_intensity along the result.
#pragma once
#include <vector>

#include "host/motion/figures.h"
#include "host/synth/frame_store.h"
#include "host/synth/pose_sequence.h"

namespace dg {

struct DanceQuality {
  double beat_hit_fraction = 0;   // music beats with a hand keyframe within `window`
  double beat_alignment = 0;      // BAS
  double intensity_correlation = 0;
  std::vector<double> keyframes_s, kinematic_beats_s;
  // Measured from the joint positions alone (figures.h), which a resting hand cannot fool:
  MotionFigures figures;                 // energy, still and repeat fractions, significant beats
  double beat_alignment_significant = 0; // BAS against the significant kinematic beats
  double beat_alignment_shifted = 0;     // the same, beats shifted by 0.15..0.85 of a period (mean)
  double energy_loud = 0, energy_quiet = 0;  // h/s over the song's upper and lower thirds by ASC_intensity
};

DanceQuality evaluate_dance(const FrameStore& frames, double fps, const std::vector<double>& music_beats,
                            StridedView<float> asc_intensity, double window = 0.05, double sigma = 0.05);

}  // namespace dg
