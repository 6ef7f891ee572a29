// The quality figures of a dance on motion whose answers are known: a figure whose joints slow
// to a stop on every beat scores a beat alignment near 1, the same motion half a beat off scores
// low, and the intensity correlation has the sign of the truth.
#include <gtest/gtest.h>

#include <cmath>

#include "host/synth/quality.h"

namespace dg {
namespace {

// Every joint swings along X with speed |sin(pi t / period)|: it stops at t = k * period.
std::vector<OutputFrame> swinging(double fps, double seconds, double period) {
  std::vector<OutputFrame> frames(static_cast<size_t>(seconds * fps));
  for (size_t i = 0; i < frames.size(); ++i) {
    const double t = i / fps;
    const double x = 0.3 * (1 - std::cos(M_PI * t / period)) * (period / M_PI);  // integral of |sin| per half-swing
    for (int k = 0; k < kModelJoints; ++k) frames[i].joints[k] = glm::dvec3(k % 2 ? x : -x, 0.1 * k, 0.0);
    frames[i].body.t = frames[i].joints[kHips];
    frames[i].mc_intensity = static_cast<float>(t);
  }
  return frames;
}

TEST(Quality, BeatAlignmentIsHighOnTheStopsAndLowBetweenThem) {
  const double fps = 30, period = 0.5;
  auto frames = swinging(fps, 10, period);
  std::vector<double> on, off;
  for (double t = 1; t < 9; t += period) on.push_back(t), off.push_back(t + period / 2);
  std::vector<float> rising(frames.size()), falling(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) rising[i] = static_cast<float>(i), falling[i] = -static_cast<float>(i);
  const DanceQuality a = evaluate_dance(frames, fps, on, rising);
  const DanceQuality b = evaluate_dance(frames, fps, off, falling);
  EXPECT_GT(a.beat_alignment, 0.9);
  EXPECT_LT(b.beat_alignment, 0.1);
  EXPECT_NEAR(a.intensity_correlation, 1.0, 1e-6);
  EXPECT_NEAR(b.intensity_correlation, -1.0, 1e-6);
  // A kinematic beat on every stop, and nowhere else.
  EXPECT_NEAR(static_cast<double>(a.kinematic_beats_s.size()), 10 / period - 1, 1.0);
}

TEST(Quality, TooShortADanceHasNoFigures) {
  const DanceQuality q = evaluate_dance(swinging(30, 0.05, 0.5), 30, {0.0}, {});
  EXPECT_EQ(q.beat_alignment, 0);
  EXPECT_EQ(q.beat_hit_fraction, 0);
}

}  // namespace
}  // namespace dg
