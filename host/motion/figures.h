// Figures of a motion measured from its joint positions alone, the way a viewer sees it (issue
// 13's definitions), for a dance and for the library's clips alike:
// - the major joints are the hips (thigh roots), knees, ankles, elbows, wrists and head;
// - lengths are in body heights h (body_height() of motion.h);
// - energy: the mean speed of the major joints, h/s;
// - still fraction: frames whose mean major-joint speed is below 0.1 h/s (a person standing);
// - repeat fraction: frames whose root-relative, heading-free pose is within 0.02 h (mean over
//   the major joints) of a pose at least 1 s earlier;
// - kinematic beats: the minima of the mean major-joint speed (Gaussian-smoothed, sigma 50 ms)
//   whose rise to the fastest speed within 0.5 s before and after is at least 0.1 h/s each;
// - foot slide: the mean horizontal speed of an ankle while it is on the floor, i.e. within
//   0.03 h above that ankle's 2nd-percentile height in the same motion (issue 14's definition);
// - foot sink: the deepest an ankle goes under where it rests (the 10th percentile of its heights
//   on the frames where it moves under 0.1 h/s horizontally), h: a foot through the floor;
// - root speed: the 99.9th percentile of the speed of the hips' midpoint, h/s;
// - ankle acceleration: the 99.9th percentile over frames and both ankles of the ankle's
//   acceleration (second differences), h/s^2: a foot that jerks (a pop) where the capture never
//   does;
// - PFC, EDGE's Physical Foot Contact score (Tseng et al. 2023) as their eval_pfc.py computes it:
//   per frame, the product of each leg's smaller horizontal displacement (ankle or toe, metres
//   per frame) and the root's acceleration (its upward part clamped at 0, normalised by the
//   motion's largest), averaged, times 10000. On the motion as given (dances and clips are 30 fps).
#pragma once
#include <vector>

#include "host/motion/library.h"

namespace dg {

constexpr int kMajorJoints = 11;
extern const int kMajorJointIndex[kMajorJoints];

struct MotionFigures {
  double body_height = 0;      // h, metres
  double energy = 0;           // h/s
  double still_fraction = 0;
  double repeat_fraction = 0;
  BlockStore<double> speed;    // per frame: mean major-joint speed, h/s (unsmoothed)
  std::vector<double> kinematic_beats_s;
  double foot_slide = 0;        // h/s
  double foot_sink = 0;         // h
  double root_speed_p999 = 0;   // h/s
  double ankle_accel_p999 = 0;  // h/s^2
  double pfc = 0;               // EDGE's PFC (lower is better)
};

struct FigureParams {
  double still_speed = 0.1;        // h/s
  double repeat_distance = 0.02;   // h
  double repeat_min_gap = 1.0;     // s
  double beat_smooth = 0.05;       // s
  double beat_rise = 0.1;          // h/s
  double beat_window = 0.5;        // s
  double floor_height = 0.03;      // h
  // The per-frame arrays (the repeat fraction's pose descriptors, 264 B a frame, and the speed):
  // all in memory by default; a dance's are held as its frames are (block_store.h).
  BlockLimits frame_limits;
};

// Per frame: the mean speed of the major joints, h/s (central differences, unsmoothed).
std::vector<double> major_joint_speed(PoseView poses, double fps, double h);

// Per frame: the speed of the root (the hips' midpoint), h/s (central differences).
std::vector<double> root_speed(PoseView poses, double fps, double h);
// The same from each frame's root point (root_point: the hips' midpoint).
glm::dvec3 root_point(const Pose& pose);
std::vector<double> root_speed(const std::vector<glm::dvec3>& roots, double fps, double h);
// Frame f's, of roots in a vector or a BlockStore.
template <class Roots>
double root_speed_at(const Roots& roots, size_t f, double fps, double h) {
  const size_t n = roots.size();
  const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
  return a == b ? 0 : glm::length(roots[b] - roots[a]) * fps / double(b - a) / h;
}

// Per ankle (left, right) and frame: its horizontal speed (h/s) where it is on the floor (within
// p.floor_height of its 2nd-percentile height), else -1: the samples foot_slide averages.
std::array<std::vector<double>, 2> foot_slide_samples(PoseView poses, double fps, double h,
                                                      const FigureParams& p = FigureParams{});

// `h` > 0 measures in that body height (a dance in its library's); 0 measures the motion's own.
MotionFigures motion_figures(PoseView poses, double fps, double h = 0,
                             const FigureParams& p = FigureParams{});

// The library's own figures, measured clip by clip the same way and weighted by frames (the root
// speed, the ankle acceleration and the foot sink: the largest clip's). The
// repeat fraction compares all pairs of a clip's frames, so it is measured on the first clips
// up to `repeat_budget_frames` in all: every dance reports it, and a database of millions of
// frames must not cost each dance minutes.
MotionFigures library_figures(const MotionLibrary& lib, size_t repeat_budget_frames = 20000);

// The library's own foot slide (each clip measured alone, as library_figures does) over the given
// global frames, each counted as often as it is given: what the source material of a dance
// slides by itself, on the frames the dance plays (frames < 0, transitions, are skipped). A
// dance that plays a library's liveliest passages plays its sweeping steps too.
double played_frames_foot_slide(const MotionLibrary& lib, StridedView<int64_t> frames);

// Beat alignment (Bailando form): the mean over music beats of exp(-d^2 / 2 sigma^2), d the
// distance to the nearest kinematic beat.
double beat_alignment_score(const std::vector<double>& kinematic_beats, const std::vector<double>& music_beats,
                            double sigma = 0.05);

}  // namespace dg
