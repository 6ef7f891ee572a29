// The viewer's figures on motions whose answers are known: a figure standing with mocap noise is
// still and has no significant kinematic beats; a swing has the energy of its speed; a motion
// that loops every 2 s repeats itself after the first loop.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "host/motion/figures.h"

namespace dg {
namespace {

Pose standing() {
  Pose p{};
  p[kHips] = {0, 1, 0};
  p[kChest] = {0, 1.4, 0};
  p[kNeck] = {0, 1.6, 0};
  p[kHead] = {0, 1.75, 0};
  p[kLThigh] = {-0.1, 0.95, 0}, p[kRThigh] = {0.1, 0.95, 0};
  p[kLKnee] = {-0.1, 0.5, 0}, p[kRKnee] = {0.1, 0.5, 0};
  p[kLAnkle] = {-0.1, 0.1, 0}, p[kRAnkle] = {0.1, 0.1, 0};
  p[kLElbow] = {-0.3, 1.3, 0}, p[kRElbow] = {0.3, 1.3, 0};
  p[kLWrist] = {-0.35, 1.05, 0}, p[kRWrist] = {0.35, 1.05, 0};
  return p;
}

TEST(Figures, StandingWithMocapNoiseIsStillAndHasNoBeats) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, 0.001);
  std::vector<Pose> poses;
  for (int f = 0; f < 300; ++f) {
    Pose p = standing();
    for (auto& j : p) j += glm::dvec3(noise(rng), noise(rng), noise(rng));
    poses.push_back(p);
  }
  const MotionFigures m = motion_figures(poses, 30);
  EXPECT_NEAR(m.body_height, 1.65, 0.01);
  EXPECT_EQ(m.still_fraction, 1.0);
  EXPECT_LT(m.energy, 0.05);
  EXPECT_TRUE(m.kinematic_beats_s.empty());
}

// Foot slide, root speed and EDGE's PFC on a figure that bobs up and down (the root accelerates)
// with planted feet, and the same figure skating its feet sideways.
TEST(Figures, PlantedFeetDoNotSlideAndSkatingOnesDo) {
  std::vector<Pose> planted, skating;
  for (int f = 0; f < 120; ++f) {
    Pose p = standing();
    const double bob = 0.05 * std::sin(2 * M_PI * f / 30.0);
    for (int j : {kHips, kChest, kNeck, kHead, kLThigh, kRThigh, kLElbow, kRElbow, kLWrist, kRWrist}) p[j].y += bob;
    p[kLToe] = p[kLAnkle] + glm::dvec3(0, -0.08, 0.12), p[kRToe] = p[kRAnkle] + glm::dvec3(0, -0.08, 0.12);
    planted.push_back(p);
    const double skate = 0.02 * f;  // 0.6 m/s on both feet
    for (int j : {kLKnee, kLAnkle, kLToe, kRKnee, kRAnkle, kRToe}) p[j].x += skate;
    skating.push_back(p);
  }
  const MotionFigures a = motion_figures(planted, 30), b = motion_figures(skating, 30);
  EXPECT_NEAR(a.foot_slide, 0.0, 1e-9);
  EXPECT_NEAR(a.pfc, 0.0, 1e-9);
  EXPECT_NEAR(b.foot_slide, 0.6 / b.body_height, 1e-6);
  // Both legs slide 2 cm a frame: PFC = 0.02^2 x the mean normalised root acceleration (upward
  // half of a sine: 1/pi) x 10000 = 1.27.
  EXPECT_NEAR(b.pfc, 4.0 / M_PI, 0.1);
  // The root's peak speed: 0.05 x 2 pi m/s at 1 Hz (central differences read a little less).
  EXPECT_NEAR(a.root_speed_p999 * a.body_height, 0.05 * 2 * M_PI, 0.01);
}

// Ankles that circle smoothly accelerate by w^2 r; one frame of the left ankle 5 cm off its path
// (a pop) gives second differences of 5 and 10 cm a frame^2, which the 99.9th percentile sees: ten
// times the smooth path's 0.44 cm.
TEST(Figures, AnkleAccelerationSeesAPop) {
  const double r = 0.1, w = 2 * M_PI;  // 10 cm at 1 Hz
  std::vector<Pose> poses;
  for (int f = 0; f < 300; ++f) {
    const double a = w * f / 30.0;
    Pose p = standing();
    for (int ankle : {kLAnkle, kRAnkle}) p[ankle] += glm::dvec3(r * std::cos(a), 0, r * std::sin(a));
    poses.push_back(p);
  }
  const MotionFigures smooth = motion_figures(poses, 30);
  // Second differences read 2 (1 - cos(w / 30)) r a frame^2 (0.2% under w^2 r).
  EXPECT_NEAR(smooth.ankle_accel_p999 * smooth.body_height, 2 * (1 - std::cos(w / 30)) * r * 900, 1e-6);
  poses[150][kLAnkle].x += 0.05;
  const MotionFigures popped = motion_figures(poses, 30);
  EXPECT_GT(popped.ankle_accel_p999, 9 * smooth.ankle_accel_p999);
}

TEST(Figures, EnergyIsTheMeanMajorJointSpeedAndLoopsRepeat) {
  // The wrists circle at 1 m/s on a 2 s loop: 2 of the 11 major joints move at 1 m/s.
  std::vector<Pose> poses;
  const double r = 1.0 / M_PI;  // radius of a 2 m circle per 2 s
  for (int f = 0; f < 300; ++f) {
    const double t = f / 30.0, a = M_PI * t;
    Pose p = standing();
    p[kLWrist] += glm::dvec3(r * std::cos(a), r * std::sin(a), 0);
    p[kRWrist] += glm::dvec3(r * std::cos(a), r * std::sin(a), 0);
    poses.push_back(p);
  }
  const MotionFigures m = motion_figures(poses, 30);
  EXPECT_NEAR(m.energy, 2.0 / 11 / 1.65, 0.01);
  // Every frame after the first 2 s loop repeats a pose at least 1 s earlier.
  EXPECT_NEAR(m.repeat_fraction, 240.0 / 300, 0.02);
  EXPECT_EQ(m.still_fraction, 0.0);
  // Walking while doing it, and turning by 90 degrees, changes no repeat: poses are compared
  // relative to the root and without heading.
  std::vector<Pose> walked = poses;
  for (size_t f = 0; f < walked.size(); ++f)
    for (auto& j : walked[f]) {
      const glm::dvec3 d = j;
      j = f < 150 ? d + glm::dvec3(0, 0, 0.01 * f) : glm::dvec3(d.z, d.y, -d.x) + glm::dvec3(3.0, 0, 0.01 * f);
    }
  EXPECT_NEAR(motion_figures(walked, 30).repeat_fraction, m.repeat_fraction, 1e-9);
}

TEST(Figures, BeatAlignmentIsOneOnTheBeatsAndFallsOffThem) {
  const std::vector<double> kin = {1.0, 1.5, 2.0};
  EXPECT_NEAR(beat_alignment_score(kin, {1.0, 1.5, 2.0}), 1.0, 1e-12);
  EXPECT_NEAR(beat_alignment_score(kin, {1.05}), std::exp(-0.5), 1e-9);  // one sigma off
  EXPECT_LT(beat_alignment_score(kin, {1.25}), 1e-5);
  EXPECT_EQ(beat_alignment_score(kin, {}), 0.0);
}

}  // namespace
}  // namespace dg
