// The dance on a rig of the user's own (--skeleton): a skeleton made here with joint names the
// name mapper does not know (so a mapping file names them), another size and unit (1.25 times the
// demo skeleton, in centimetres) and another rest pose (arms hanging 45 degrees, not a T-pose).
// Its body-model joints follow the dance scaled to the rig, its ankles land on the planted feet,
// and a rig that lacks joints is refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtx/rotate_vector.hpp>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "host/synth/bvh_export.h"
#include "host/synth/footplant.h"
#include "host/synth/pose_sequence.h"
#include "host/util/error.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

constexpr double kRigScale = 1.25;

// The demo skeleton renamed J00, J01..., scaled, in centimetres, with A-pose arms; and the mapping
// file that names its joints for the body model.
std::string write_rig(const std::string& dir, const MotionClip& demo) {
  BvhClip rig = demo.skeleton;
  nlohmann::json mapping;
  std::vector<bool> left_arm(rig.joints.size(), false), right_arm(rig.joints.size(), false);
  for (size_t i = 0; i < rig.joints.size(); ++i) {
    BvhJoint& j = rig.joints[i];
    for (int k = 0; k < kModelJoints; ++k)
      if (demo.mapping.joint[k] == static_cast<int>(i)) mapping[kModelJointNames[k]] = "J" + std::to_string(100 + i);
    const int p = j.parent;
    left_arm[i] = p >= 0 && (p == demo.mapping.joint[kLShoulder] || left_arm[p]);
    right_arm[i] = p >= 0 && (p == demo.mapping.joint[kRShoulder] || right_arm[p]);
    auto pose = [&](glm::dvec3 v) {
      if (left_arm[i]) v = glm::rotateZ(v, glm::radians(-45.0));
      if (right_arm[i]) v = glm::rotateZ(v, glm::radians(45.0));
      return v * (100.0 * kRigScale * demo.mapping.scale);
    };
    j.offset = pose(j.offset);
    j.end_offset = pose(j.end_offset);
  }
  for (size_t i = 0; i < rig.joints.size(); ++i) rig.joints[i].name = "J" + std::to_string(100 + i);
  rig.frame_time = 1.0 / 30;
  rig.frames = 1;
  rig.motion.assign(rig.channels, 0.0);
  write_bvh(dir + "/rig.bvh", rig);
  std::ofstream(dir + "/rig.json") << mapping.dump(1);
  return dir + "/rig.bvh";
}

TEST(Rig, TheDanceOnARigOfItsOwnFollowsTheScaledPoseAndKeepsItsFeet) {
  const std::string dir = test::temp_dir("rig");
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  const MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  auto song = assets::make_demo_song();
  write_wav(dir + "/song.wav", song.samples, song.sample_rate, song.channels);
  const Choreography ch = synthesize(g, analyze_music_file(dir + "/song.wav", MusicParams{}, *cpu), SynthParams{}, *cpu);
  std::vector<OutputFrame> frames = pose_sequence(g, ch);
  clean_footplants(frames, contacts_along(g, ch), ch.fps, FootplantParams{});

  const std::string path = write_rig(dir, g.library.clips[0]);
  EXPECT_THROW(load_rig(path, MotionParams{}), Error) << "its joint names are its own";
  MotionParams rp;
  rp.mapping = read_mapping_file(dir + "/rig.json");
  const MotionClip rig = load_rig(path, rp);
  EXPECT_EQ(rig.mapping.units, "cm");
  const double s = rig.body_height / rest_body_height(g.library.clips[0].skeleton, g.library.clips[0].mapping);
  EXPECT_NEAR(s, kRigScale, 1e-9);
  std::vector<OutputFrame> scaled = frames;
  for (auto& f : scaled)
    for (auto& p : f.joints) p *= s;
  const BvhClip out = retarget_to_bvh(rig, scaled, ch.fps);
  ASSERT_EQ(out.joints.size(), rig.skeleton.joints.size());
  EXPECT_EQ(out.joints[0].name, "J100");
  const BvhClip back = parse_bvh(format_bvh(out), "rig-dance.bvh");
  // The same dance on the library's own skeleton: the rig's ankles must move exactly as its ankles
  // do, scaled, so that what the cleanup planted stays planted on the rig.
  const BvhClip own = retarget_to_bvh(g.library.clips[0], frames, ch.fps);
  const SkeletonMapping& om = g.library.clips[0].mapping;
  std::vector<glm::dmat4> w, wo;
  double worst = 0, worst_ankle = 0;
  for (int64_t f = 0; f < back.frames; f += 3) {
    forward_kinematics(back, f, w);
    forward_kinematics(own, f, wo);
    for (int k = 0; k < kModelJoints; ++k) {
      const glm::dvec3 p = to_world(rig.mapping, glm::dvec3(w[rig.mapping.joint[k]][3]));
      worst = std::max(worst, glm::length(p - scaled[f].joints[k]));
      if (k == kLAnkle || k == kRAnkle)
        worst_ankle = std::max(worst_ankle, glm::length(p - s * to_world(om, glm::dvec3(wo[om.joint[k]][3]))));
    }
  }
  EXPECT_LT(worst, 0.03 * s) << "metres";
  EXPECT_LT(worst_ankle, 0.001 * s) << "metres";
}

// The command line: --skeleton with its mapping puts both outputs on the rig, with the rig's joint
// names and offsets; without --bvh or --gltf, or without the mapping its names need, it says why.
TEST(Rig, DanceWritesTheBvhAndGltfOnTheRig) {
  const std::string dir = test::temp_dir("rig-cli");
  std::filesystem::create_directories(dir + "/clips");
  MotionClip first;
  for (auto& c : assets::make_demo_motion_library()) {
    write_bvh(dir + "/clips/" + c.name + ".bvh", c.bvh);
    if (first.name.empty()) first = make_motion_clip(c.bvh, c.name, 0, MotionParams{});
  }
  const std::string rig = write_rig(dir, first);
  auto song = assets::make_demo_song();
  write_wav(dir + "/song.wav", song.samples, song.sample_rate, song.channels);
  const std::string base = "dance --music " + dir + "/song.wav --motion " + dir + "/clips --quiet --skeleton " + rig;
  std::string out;
  ASSERT_EQ(test::run_cli(base + " --skeleton-mapping " + dir + "/rig.json --bvh " + dir + "/d.bvh --gltf " + dir + "/d.glb", &out), 0) << out;
  const BvhClip d = read_bvh(dir + "/d.bvh");
  const BvhClip r = read_bvh(rig);
  ASSERT_EQ(d.joints.size(), r.joints.size());
  for (size_t i = 0; i < d.joints.size(); ++i) {
    EXPECT_EQ(d.joints[i].name, r.joints[i].name);
    EXPECT_LT(glm::length(d.joints[i].offset - r.joints[i].offset), 1e-4) << d.joints[i].name;
  }
  EXPECT_GT(std::filesystem::file_size(dir + "/d.glb"), 1000u);
  EXPECT_EQ(test::run_cli(base, &out), 2) << out;
  EXPECT_NE(out.find("--skeleton needs --bvh or --gltf"), std::string::npos) << out;
  EXPECT_EQ(test::run_cli(base + " --bvh " + dir + "/e.bvh", &out), 1) << out;
  EXPECT_NE(out.find("rig.bvh"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/e.bvh"));
}

TEST(Rig, ARigThatLacksBodyModelJointsIsRefusedByName) {
  const std::string dir = test::temp_dir("rig-bad");
  std::ofstream(dir + "/arm.bvh") << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition "
                                     "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 "
                                     "Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
                                     "MOTION\nFrames: 1\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n";
  try {
    load_rig(dir + "/arm.bvh", MotionParams{});
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("arm.bvh"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("left_knee"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dg
