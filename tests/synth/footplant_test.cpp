// Foot contacts and the footplant cleanup on hand-made poses: a drifting planted foot is held,
// the legs keep their lengths and their knees bend smoothly, an unreachable hold lowers the
// pelvis instead of stretching the leg, and a foot that never touches its floor has no contacts.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>

#include "host/graph/motion_graph.h"
#include "host/motion/figures.h"
#include "host/motion/foot_contacts.h"
#include "host/music/analysis.h"
#include "host/synth/footplant.h"
#include "render/plot.h"
#include "render/rasterizer.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

// A standing figure about 1.7 m tall, facing +Z, its pelvis at (x, 0.95, z).
Pose standing(double x = 0, double z = 0) {
  Pose p{};
  auto at = [&](int j, double px, double py, double pz) { p[j] = glm::dvec3(x + px, py, z + pz); };
  at(kHips, 0, 0.95, 0), at(kChest, 0, 1.25, 0), at(kNeck, 0, 1.5, 0), at(kHead, 0, 1.7, 0);
  at(kLShoulder, 0.18, 1.45, 0), at(kLElbow, 0.2, 1.17, 0), at(kLWrist, 0.2, 0.92, 0);
  at(kRShoulder, -0.18, 1.45, 0), at(kRElbow, -0.2, 1.17, 0), at(kRWrist, -0.2, 0.92, 0);
  at(kLThigh, 0.1, 0.93, 0), at(kLKnee, 0.1, 0.5, 0.04), at(kLAnkle, 0.1, 0.08, 0), at(kLToe, 0.1, 0.02, 0.14);
  at(kRThigh, -0.1, 0.93, 0), at(kRKnee, -0.1, 0.5, 0.04), at(kRAnkle, -0.1, 0.08, 0), at(kRToe, -0.1, 0.02, 0.14);
  return p;
}

std::vector<OutputFrame> frames_of(const std::vector<Pose>& poses) {
  std::vector<OutputFrame> out(poses.size());
  for (size_t f = 0; f < poses.size(); ++f) out[f].joints = poses[f], out[f].body = body_frame(poses[f].data());
  return out;
}

// The left foot labelled planted on every frame (or over frames from..to-1), the right one never.
FootContacts left_foot_planted(size_t frames, size_t from = 0, size_t to = SIZE_MAX) {
  FootContacts c;
  c[kLeftFoot].assign(frames, 0);
  c[kRightFoot].assign(frames, 0);
  for (size_t f = from; f < std::min(frames, to); ++f) c[kLeftFoot][f] = 1;
  return c;
}

// 70 frames of a stance whose left leg slides 12 cm over frames from..to-1 (a transition between
// two stances), with some mocap jitter, and the left foot's contacts before and after it.
std::vector<Pose> left_foot_steps(int from, int to) {
  std::vector<Pose> poses;
  for (int f = 0; f < 70; ++f) {
    Pose p = standing();
    const double x = f < from ? 0.0 : (f >= to ? 0.12 : 0.12 * (f - from) / (to - from));
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].x += x + 0.002 * std::sin(f);
    poses.push_back(p);
  }
  return poses;
}
FootContacts left_foot_planted_apart(size_t frames, size_t first_end, size_t second_begin) {
  FootContacts c = left_foot_planted(frames, 0, first_end);
  for (size_t f = second_begin; f < frames; ++f) c[kLeftFoot][f] = 1;
  return c;
}

double leg_length(const Pose& p, int foot) {
  return glm::length(p[knee_of(foot)] - p[thigh_of(foot)]) + glm::length(p[ankle_of(foot)] - p[knee_of(foot)]);
}

// The left foot is planted over frames 20..59 but its lower leg drifts 5 cm along X (as a
// skating graph transition would play it); the right foot steps in the air meanwhile.
std::vector<Pose> drifting_stance() {
  std::vector<Pose> poses;
  for (int f = 0; f < 80; ++f) {
    Pose p = standing();
    const double drift = f < 20 ? 0.0 : (f > 59 ? 0.05 : 0.05 * (f - 20) / 39.0);
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].x += drift;
    const double lift = 0.15 * std::max(0.0, std::sin(M_PI * (f - 20) / 40.0));
    for (int j : {kRKnee, kRAnkle, kRToe}) p[j].y += lift, p[j].z += lift;
    poses.push_back(p);
  }
  return poses;
}

TEST(FootContacts, APlantedFootIsInContactAndALiftedOneIsNot) {
  const FootContacts c = detect_foot_contacts(drifting_stance(), 30);
  for (int f = 22; f < 58; ++f) EXPECT_TRUE(c[kLeftFoot][f]) << f;  // 5 cm in 1.3 s: slow enough
  int right_up = 0;
  for (int f = 30; f < 50; ++f) right_up += !c[kRightFoot][f];
  EXPECT_EQ(right_up, 20) << "a foot over 8 cm (release-height, 0.05 h) up is in the air";
  // Hysteresis: rising through contact-height (0.03 h, 5 cm) does not release the foot yet.
  EXPECT_TRUE(c[kRightFoot][25]);
}

TEST(FootContacts, AFootThatNeverTouchesItsFloorHasNoContacts) {
  // A swimming kick: both feet always move fast.
  std::vector<Pose> poses;
  for (int f = 0; f < 90; ++f) {
    Pose p = standing();
    for (int foot = 0; foot < 2; ++foot)
      for (int j : {knee_of(foot), ankle_of(foot), toe_of(foot)}) p[j].x += 0.3 * std::sin(0.8 * f + foot * M_PI);
    poses.push_back(p);
  }
  const FootContacts c = detect_foot_contacts(poses, 30);
  EXPECT_TRUE(contact_runs(c).empty());
}

TEST(Footplant, ADriftingPlantedFootIsHeldAndTheLegsKeepTheirLengths) {
  std::vector<Pose> poses = drifting_stance();
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted(poses.size(), 20, 60);
  FootplantParams p;
  p.foot_carry_root = 0;  // the hold and the IK alone (the carried root has its own test)
  const FootplantReport r = clean_footplants(frames, c, 30, p);
  EXPECT_EQ(r.contacts, 1);
  const int blend = static_cast<int>(std::lround(p.foot_blend * 30));
  // Held within 1 mm per frame between the blends (and over the whole contact, as it drifted 5 cm).
  const glm::dvec3 held = frames[20].joints[kLAnkle];
  for (int f = 20; f < 60; ++f) {
    EXPECT_LT(glm::length(frames[f].joints[kLAnkle] - held), 1e-3) << f;
    if (f > 20) {
      EXPECT_LT(glm::length(frames[f].joints[kLAnkle] - frames[f - 1].joints[kLAnkle]), 1e-3) << f;
    }
  }
  EXPECT_NEAR(held.x, 0.1 + 0.025, 2e-3);  // the mean of the drift
  EXPECT_NEAR(held.y, 0.08, 1e-9);          // the height it rests at
  double worst_knee_step = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    for (int foot = 0; foot < 2; ++foot)
      EXPECT_NEAR(leg_length(frames[f].joints, foot), leg_length(poses[f], foot), 0.01 * leg_length(poses[f], foot)) << f;
    // The thigh and shin each keep their lengths, not only their sum.
    EXPECT_NEAR(glm::length(frames[f].joints[kLKnee] - frames[f].joints[kLThigh]), glm::length(poses[f][kLKnee] - poses[f][kLThigh]), 1e-9);
    if (f > 0) worst_knee_step = std::max(worst_knee_step, glm::length(frames[f].joints[kLKnee] - frames[f - 1].joints[kLKnee]));
  }
  // No pop: the knee moves smoothly (the foot's correction is at most 2.5 cm, blended over frames).
  EXPECT_LT(worst_knee_step, 0.01);
  // Outside the contact and its blends, nothing moves.
  for (int f : {0, 20 - blend - 1, 60 + blend + 1, 79}) EXPECT_EQ(frames[f].joints[kLAnkle], poses[f][kLAnkle]) << f;
}

// The left foot is labelled planted from frame 20, where it is still 3 cm above the height it
// comes to rest at six frames later (a foot settling as it lands): it is held where it rests,
// not hovering at its landing height over the whole contact.
TEST(Footplant, ASettlingFootIsHeldWhereItComesToRest) {
  std::vector<Pose> poses;
  for (int f = 0; f < 80; ++f) {
    Pose p = standing();
    const double above = f < 20 ? 0.03 + 0.01 * (20 - f) : std::max(0.0, 0.03 * (26 - f) / 6.0);
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].y += above;
    poses.push_back(p);
  }
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted(poses.size(), 20, 60);
  FootplantParams p;
  p.foot_carry_root = 0;
  clean_footplants(frames, c, 30, p);
  for (int f = 20; f < 60; ++f) EXPECT_NEAR(frames[f].joints[kLAnkle].y, 0.08, 1e-6) << f;
}

// Eq. 10 between two bent-kneed poses straightens the legs, and the feet dip through the floor:
// here the planted left foot dips 6 cm over frames 38..42 of its contact. It is held where it
// rests (within the 5 mm the ground allows for a planted ankle's jitter), not at the dip, and no
// frame puts it further under.
TEST(Footplant, ATransitionsDipThroughTheFloorIsNotWhereTheFootStands) {
  std::vector<Pose> poses;
  for (int f = 0; f < 80; ++f) {
    Pose p = standing();
    const double dip = f >= 38 && f <= 42 ? 0.06 : 0.0;
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].y -= dip;
    poses.push_back(p);
  }
  FrameStore frames = frames_of(poses);
  FootplantParams p;
  p.foot_carry_root = 0;
  clean_footplants(frames, left_foot_planted(poses.size(), 10, 70), 30, p);
  const double h = body_height(poses), ground = 0.08 - 0.003 * h;
  for (int f = 0; f < 80; ++f) EXPECT_GE(frames[f].joints[kLAnkle].y, ground - 1e-6) << f;
  for (int f = 10; f < 70; ++f) EXPECT_NEAR(frames[f].joints[kLAnkle].y, ground, 1e-6) << f;
}

TEST(Footplant, AHoldOutOfReachLowersThePelvisInsteadOfStretchingTheLeg) {
  // The whole figure rises 6 cm, legs straight, while the left foot is labelled planted: held at
  // its landing height, the straight leg cannot reach it from the risen pelvis.
  std::vector<Pose> poses;
  for (int f = 0; f < 40; ++f) {
    Pose p = standing();
    p[kLKnee].z = 0.0;  // a straight left leg
    const double rise = 0.06 * std::sin(M_PI * f / 39.0);
    for (auto& j : p) j.y += rise;
    poses.push_back(p);
  }
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted(poses.size());
  const FootplantReport r = clean_footplants(frames, c, 30, FootplantParams{});
  EXPECT_GT(r.max_root_drop_m, 0.01);
  for (size_t f = 0; f < frames.size(); ++f) {
    EXPECT_LT(glm::length(frames[f].joints[kLAnkle] - poses[0][kLAnkle]), 1e-3) << f;
    const double thigh = glm::length(poses[f][kLKnee] - poses[f][kLThigh]);
    EXPECT_NEAR(glm::length(frames[f].joints[kLKnee] - frames[f].joints[kLThigh]), thigh, 1e-6) << f;
    EXPECT_LE(frames[f].joints[kHips].y, poses[f][kHips].y + 1e-12) << f;
  }
  EXPECT_NEAR(r.max_root_drop_m, 0.06, 0.005);  // about what the rise asks for
}

TEST(Footplant, OffLeavesThePosesAlone) {
  std::vector<Pose> poses = drifting_stance();
  FrameStore frames = frames_of(poses);
  FootplantParams p;
  p.no_foot_cleanup = true;
  const FootplantReport r = clean_footplants(frames, detect_foot_contacts(poses, 30), 30, p);
  EXPECT_EQ(r.contacts, 0);
  for (size_t f = 0; f < frames.size(); ++f) EXPECT_EQ(frames[f].joints, poses[f]);
}

// The left foot is planted while its leg swings back under the body by 12 cm, and the root stands
// still (as Eq. 10 turns the legs of a transition while the root follows its own spline): the
// body travels forward over the foot, which stays where it is, and the root keeps a steady pace.
TEST(Footplant, TheBodyTravelsOverAPlantedFoot) {
  std::vector<Pose> poses;
  for (int f = 0; f < 60; ++f) {
    Pose p = standing();
    const double back = f < 20 ? 0.0 : (f >= 44 ? 0.12 : 0.005 * (f - 20));
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].z -= back;
    poses.push_back(p);
  }
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted(poses.size());
  const FootplantReport r = clean_footplants(frames, c, 30, FootplantParams{});
  EXPECT_EQ(r.contacts, 1);
  for (size_t f = 1; f < frames.size(); ++f) {
    EXPECT_LT(glm::length(frames[f].joints[kLAnkle] - frames[f - 1].joints[kLAnkle]), 1e-3) << f;
    const glm::dvec3 step = frames[f].joints[kHips] - frames[f - 1].joints[kHips];
    EXPECT_LT(glm::length(step), 0.0051) << f;  // the leg's own 5 mm a frame, no jump
  }
  EXPECT_NEAR(frames[59].joints[kHips].z - poses[59][kHips].z, 0.12, 1e-6) << "the body travelled over the foot";
  EXPECT_NEAR(frames[59].joints[kLAnkle].z, poses[0][kLAnkle].z, 1e-3);
  // The carried root moves the body rigidly: the upper body keeps its shape over the hips.
  for (size_t f = 0; f < frames.size(); ++f)
    for (int j : {kHead, kLWrist, kRWrist}) {
      EXPECT_NEAR(glm::length((frames[f].joints[j] - frames[f].joints[kHips]) - (poses[f][j] - poses[f][kHips])), 0, 1e-9) << f;
    }
}

// A labelled foot that sweeps 20 cm a frame (a transition that swings the leg, not a stance) may
// not throw the root: the corrected root moves at most foot-carry-root (in h/s).
TEST(Footplant, ASweepingLabelledFootCannotThrowTheRoot) {
  std::vector<Pose> poses;
  for (int f = 0; f < 30; ++f) {
    Pose p = standing();
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].x += 0.2 * std::sin(0.9 * f);
    poses.push_back(p);
  }
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted(poses.size());
  const FootplantParams p;
  clean_footplants(frames, c, 30, p);
  const double h = body_height(poses);
  for (size_t f = 1; f < frames.size(); ++f) {
    glm::dvec3 step = frames[f].body.t - frames[f - 1].body.t;
    step.y = 0;
    EXPECT_LE(glm::length(step), p.foot_carry_root * h / 30 + 1e-9) << f;
  }
}

// Two contacts of the same foot at places 12 cm apart, with a short step between: the ankle moves
// from one hold to the other without a jump.
TEST(Footplant, TwoContactsAtDifferentPlacesBlendWithoutAJump) {
  const std::vector<Pose> poses = left_foot_steps(30, 40);
  FrameStore frames = frames_of(poses);
  clean_footplants(frames, left_foot_planted_apart(poses.size(), 28, 42), 30, FootplantParams{});
  double worst = 0;
  for (size_t f = 1; f < frames.size(); ++f)
    worst = std::max(worst, glm::length(frames[f].joints[kLAnkle] - frames[f - 1].joints[kLAnkle]));
  // 12 cm over the 14 frames between the holds, eased: at most about twice the mean step.
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(glm::length(frames[10].joints[kLAnkle] - frames[0].joints[kLAnkle]), 1e-3);
  EXPECT_LT(glm::length(frames[60].joints[kLAnkle] - frames[69].joints[kLAnkle]), 1e-3);
}

// Two contacts of one foot 12 cm apart with a gap of 6 frames between them, shorter than
// foot-blend (9 frames): each blend stays within the gap, so inside either contact the foot does
// not move (blends reaching into the neighbour pulled it towards the other spot, up to 10 mm a frame
// here), and the two raised cosines that span the gap sum to one: the foot eases from one spot to
// the other in a single sweep, no step of it longer than the cosine's peak, pi / 2 x the mean.
TEST(Footplant, ABlendStaysWithinTheGapToTheFootsNextContact) {
  const std::vector<Pose> poses = left_foot_steps(30, 36);
  FrameStore frames = frames_of(poses);
  const FootContacts c = left_foot_planted_apart(poses.size(), 30, 36);
  FootplantParams p;
  p.foot_carry_root = 0;  // the foot's own path, not the body's
  ASSERT_GT(std::lround(p.foot_blend * 30), 6);
  clean_footplants(frames, c, 30, p);
  auto step = [&](int f) { return glm::length(frames[f].joints[kLAnkle] - frames[f - 1].joints[kLAnkle]); };
  for (int f = 1; f < 70; ++f) {
    if (f < 30 || f > 36) {
      EXPECT_LT(step(f), 1e-3) << f;
    }
  }
  double worst = 0, travelled = 0;
  for (int f = 30; f <= 36; ++f) worst = std::max(worst, step(f)), travelled += frames[f].joints[kLAnkle].x - frames[f - 1].joints[kLAnkle].x;
  EXPECT_NEAR(travelled, 0.12, 0.01);
  EXPECT_LT(worst, M_PI / 2 * 0.12 / 7 * 1.1);
}

// A foot labelled planted while its source slides (1 cm a frame, as a transition can carry it) is
// held, and after the contact it must catch up with its source. Over a blend of 0.15 s alone it turns
// about 6 times sharper than the limit given (17.6 mm a frame^2 against 3); the blend lengthens so
// that it turns within about the limit.
TEST(Footplant, AFootHeldWhileItsSourceSlidesCatchesUpWithinTheAccelerationLimit) {
  std::vector<Pose> poses;
  for (int f = 0; f < 90; ++f) {
    Pose p = standing();
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].z += 0.01 * f;  // the leg slides forward under the body
    poses.push_back(p);
  }
  auto sharpest = [](const FrameStore& frames) {
    double a = 0;
    for (size_t f = 1; f + 1 < frames.size(); ++f)
      a = std::max(a, glm::length(frames[f + 1].joints[kLAnkle] - 2.0 * frames[f].joints[kLAnkle] + frames[f - 1].joints[kLAnkle]));
    return a;
  };
  FootplantParams fixed;
  fixed.foot_blend = 0.15;
  fixed.foot_carry_root = 0;  // the foot's own catch-up, not the body's
  FootplantParams limited = fixed;
  limited.ankle_accel_limit = 0.003;  // 3 mm a frame^2
  FrameStore a = frames_of(poses), b = frames_of(poses);
  clean_footplants(a, left_foot_planted(poses.size(), 20, 45), 30, fixed);
  clean_footplants(b, left_foot_planted(poses.size(), 20, 45), 30, limited);
  std::cout << "sharpest ankle turn: foot-blend " << 1000 * sharpest(a) << " mm a frame^2, limited " << 1000 * sharpest(b) << "\n";
  EXPECT_GT(sharpest(a), 3 * limited.ankle_accel_limit);
  EXPECT_LT(sharpest(b), 1.5 * limited.ankle_accel_limit);
  for (int f = 21; f < 45; ++f) EXPECT_LT(glm::length(b[f].joints[kLAnkle] - b[f - 1].joints[kLAnkle]), 1e-3) << f;
}

// Golden images, kept after looking at them: five frames of a planted foot that drifts 15 cm,
// overlaid (each pixel the darkest of the five), before and after the cleanup. Before, the left
// foot is smeared along the floor; after, both feet stand in one place, the body travels half the
// drift over them (the root carried by the stance) and the knee follows the hip.
// Regenerate with DANCEGRAPH_UPDATE_GOLDEN=1 and look at them.
TEST(Footplant, GoldenImagesOfAPlantedFootBeforeAndAfter) {
  std::vector<Pose> poses;
  for (int f = 0; f < 60; ++f) {
    Pose p = standing();
    const double drift = 0.15 * f / 59.0;
    for (int j : {kLKnee, kLAnkle, kLToe}) p[j].x += drift;
    poses.push_back(p);
  }
  FrameStore after = frames_of(poses);
  FootContacts c;
  c[kLeftFoot].assign(poses.size(), 1);
  c[kRightFoot].assign(poses.size(), 1);
  clean_footplants(after, c, 30, FootplantParams{});
  RenderOptions ro;
  ro.width = 320;
  ro.height = 180;
  const Rasterizer r(ro);
  const glm::dvec3 target(0.05, 0.45, 0), eye(0.05, 0.7, 2.2);
  const bool update = std::getenv("DANCEGRAPH_UPDATE_GOLDEN") != nullptr;
  const std::string dir = test::temp_dir("footplant-golden");
  for (const auto& [name, seq] : {std::pair<const char*, std::vector<Pose>>{"footplant_before", poses},
                                  std::pair<const char*, std::vector<Pose>>{"footplant_after", joint_positions(after)}}) {
    std::vector<unsigned char> overlay(320 * 180 * 3, 255), rgb(320 * 180 * 3);
    for (int f : {0, 15, 30, 45, 59}) {
      r.render(seq[f], eye, target, 0.7, 0.0, rgb.data());
      for (size_t i = 0; i < rgb.size(); ++i) overlay[i] = std::min(overlay[i], rgb[i]);
    }
    const std::string golden = std::string(DG_SOURCE_DIR) + "/tests/golden/" + name + ".png";
    if (update) {
      write_image(golden, 320, 180, overlay.data());
      continue;
    }
    const std::string got = dir + "/" + name + ".png";
    write_image(got, 320, 180, overlay.data());
    OIIO::ImageBuf a(got), b(golden);
    ASSERT_TRUE(b.read()) << "missing golden image " << golden;
    // The renderer's tolerance (tests/render/rasterizer_test.cpp): a level or two of rounding.
    auto cmp = OIIO::ImageBufAlgo::compare(a, b, 0.02f, 0.02f);
    EXPECT_LE(cmp.nfail, 10u) << name << ": " << cmp.nfail << " pixels differ (max " << cmp.maxerror << ")";
    EXPECT_LT(cmp.meanerror, 0.002) << name;
  }
}

// On a real dance: the cleanup halves the foot slide measured from the output (issue 14's
// definition), and every leg keeps its length within 1%.
TEST(Footplant, ARealDanceSlidesLessAndKeepsItsLegs) {
  DG_REQUIRE_DATA(data);
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& f : find_bvh_files({data + "/bvh/cmu_05_dance_cc"})) lib.clips.push_back(load_motion_clip(f, MotionParams{}));
  const MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  const MusicFeatures m = analyze_music_file(data + "/audio_beats/gtzan/disco.00002.wav", MusicParams{}, *cpu);
  const Choreography ch = synthesize(g, m, SynthParams{}, *cpu);
  const std::vector<OutputFrame> before = pose_sequence(g, ch);
  FrameStore after = before;
  const FootplantReport r = clean_footplants(after, contacts_along(g, ch), 30, FootplantParams{});
  const double h = g.library.clips[0].body_height;
  const double slide_before = motion_figures(joint_positions(before), 30, h).foot_slide;
  const double slide_after = motion_figures(joint_positions(after), 30, h).foot_slide;
  std::cout << "foot slide " << slide_before << " h/s -> " << slide_after << " h/s, " << r.contacts
            << " contacts held, largest correction " << 100 * r.max_correction_m << " cm\n";
  EXPECT_LT(slide_after, 0.7 * slide_before);
  EXPECT_GT(r.contacts, 10);
  // The feet stand on one ground: measured from the output (figures.h's foot sink), no ankle goes
  // more than 1 cm under where it rests. Each clip on its own floor and each transition's dip held
  // as the foot's rest sank one 5.3 cm in this dance.
  const double sink = motion_figures(joint_positions(after), 30, h).foot_sink * h;
  std::cout << "an ankle " << 100 * sink << " cm at most under where it rests\n";
  EXPECT_LT(sink, 0.01);
  // Nor does a foot pop: the ankles' sharpest accelerations (figures.h, the 99.9th percentile)
  // stay under the uncleaned dance's (0.71 times here, the swings eased between the spots over
  // blends of 0.3 s; 1.39 times with 0.15 s blends). Blends that drew a swinging foot towards the
  // spot it stood on, by a growing part of its distance, and let it go as it moved off took them
  // to 2.03 times.
  const double accel_before = motion_figures(joint_positions(before), 30, h).ankle_accel_p999;
  const double accel_after = motion_figures(joint_positions(after), 30, h).ankle_accel_p999;
  std::cout << "ankle acceleration p99.9 " << accel_before << " h/s^2 -> " << accel_after << "\n";
  EXPECT_LT(accel_after, accel_before);
  // Planted feet stay planted: between a contact's blends the ankle moves under 1 mm a frame, and
  // that covers most of the labelled contact frames (the rest: a label on a foot the dance lifts
  // off its floor, a transition's sweep let go, two pieces blending).
  const FootContacts labels = contacts_along(g, ch);
  size_t labelled = 0, planted = 0;
  for (int foot = 0; foot < 2; ++foot)
    for (size_t f = 1; f < after.size(); ++f) {
      labelled += labels[foot][f] && labels[foot][f - 1];
      if (!r.planted[foot][f] || !r.planted[foot][f - 1]) continue;
      ++planted;
      EXPECT_LT(glm::length(after[f].joints[ankle_of(foot)] - after[f - 1].joints[ankle_of(foot)]), 1e-3) << foot << " " << f;
    }
  std::cout << planted << " of " << labelled << " labelled frame pairs held at one spot\n";
  EXPECT_GT(planted, labelled * 7 / 10);
  for (size_t f = 0; f < after.size(); ++f)
    for (int foot = 0; foot < 2; ++foot)
      ASSERT_NEAR(leg_length(after[f].joints, foot), leg_length(before[f].joints, foot), 0.01 * leg_length(before[f].joints, foot)) << f;
}

}  // namespace
}  // namespace dg
