// The body model and the motion features.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "assets/demo_motion.h"
#include "host/util/error.h"
#include "host/io/bvh.h"
#include "host/motion/motion.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

// A skeleton of two joints: it parses, but it is no person.
const char* kTiny =
    "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Chest\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
    "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: .0333333\n"
    "1 2 3 0 0 0 0 0 0\r\n1 2 3 90 0 0 0 0 0\n";

TEST(Motion, EveryRealClipLoadsAndMaps) {
  DG_REQUIRE_DATA(data);
  int n = 0;
  for (auto& f : find_bvh_files({data + "/bvh"})) {
    MotionClip c = load_motion_clip(f, MotionParams{});
    ++n;
    EXPECT_GT(c.size(), 10u) << f;
    // A person: 1.2 to 2.2 m from ankle to head, standing on the Y-up axis.
    const Pose& p = c.poses[0];
    const double height = p[kHead].y - std::min(p[kLAnkle].y, p[kRAnkle].y);
    EXPECT_GT(height, 1.0) << f << " units " << c.mapping.units;
    EXPECT_LT(height, 2.2) << f << " units " << c.mapping.units;
    // Left is left: the left thigh lies on the body frame's -X side (X points right).
    const glm::dvec3 l = glm::transpose(c.frames[0].R) * (p[kLThigh] - c.frames[0].t);
    EXPECT_LT(l.x, 0) << f;
    EXPECT_EQ(std::lround(c.fps), 30);
  }
  // Every .bvh file of the folder (counted independently of find_bvh_files) was loaded.
  int on_disk = 0;
  for (auto& e : std::filesystem::recursive_directory_iterator(data + "/bvh"))
    on_disk += e.is_regular_file() && e.path().extension() == ".bvh";
  EXPECT_GT(on_disk, 0);
  EXPECT_EQ(n, on_disk);
}

TEST(Motion, ResamplingKeepsDurationAcrossFrameRates) {
  DG_REQUIRE_DATA(data);
  // 120 fps and 60 fps sources land on the same 30 fps grid, with the same duration.
  MotionClip a = load_motion_clip(data + "/bvh/cmu_mb_friendly/01_01.bvh", MotionParams{});
  EXPECT_NEAR(a.duration(), (2752 - 1) / 120.0, 1.0 / 30);
  MotionClip b = load_motion_clip(data + "/bvh/cmu_05_dance_cc/005_02.bvh", MotionParams{});
  EXPECT_NEAR(b.duration(), (562 - 1) / 60.0, 1.0 / 30);
}

TEST(Motion, KeyframesAreTheKnownStops) {
  // The demo clips stop both hands at every key pose (minimum-jerk trajectories).
  MotionParams mp;
  mp.hand_smooth = 0;
  for (auto& dc : assets::make_demo_motion_library()) {
    if (dc.name != "wave_slow") continue;
    MotionClip c = make_motion_clip(dc.bvh, dc.name, 0, mp);
    // The arms move between every pair of key poses in this clip, so each interior key pose is
    // a keyframe of the hand that moves there.
    std::vector<int> all = c.keyframes[0];
    all.insert(all.end(), c.keyframes[1].begin(), c.keyframes[1].end());
    for (size_t k = 1; k + 1 < dc.key_times.size(); ++k) {
      const int f = static_cast<int>(std::lround(dc.key_times[k] * c.fps));
      bool found = false;
      for (int kf : all) found |= std::abs(kf - f) <= 1;
      EXPECT_TRUE(found) << "key pose " << k << " at frame " << f;
    }
    // MC_stop peaks at keyframes and MC_intensity is positive between them.
    for (int kf : c.keyframes[0]) EXPECT_GE(c.mc_stop[kf], 0.99);
    double mi = 0;
    for (double v : c.mc_intensity) mi = std::max(mi, v);
    EXPECT_GT(mi, 0.1);
  }
}

TEST(Motion, SyntheticStopsGiveExactlyThoseKeyframes) {
  // A hand that moves with speed |sin(pi t / T)| (stops every T seconds) in the body frame.
  MotionClip c;
  c.fps = 30;
  const int n = 300;
  const int stop_every = 24;
  for (int f = 0; f < n; ++f) {
    Pose p{};
    p[kHips] = {0, 1, 0};
    p[kChest] = {0, 1.5, 0};
    p[kLThigh] = {0.1, 0.95, 0};
    p[kRThigh] = {-0.1, 0.95, 0};
    // Position: integral of |sin|, i.e. a cosine ramp between stops.
    const double phase = double(f % stop_every) / stop_every;
    const double cycles = f / stop_every;
    const double x = 0.3 * (cycles + (1 - std::cos(M_PI * phase)) / 2);
    p[kLWrist] = {0.5, 1.2 + x, 0};
    p[kRWrist] = {-0.5, 1.2 + x, 0};
    c.poses.push_back(p);
    c.frames.push_back(body_frame(p.data()));
  }
  MotionParams mp;
  mp.hand_smooth = 0;
  compute_motion_features(c, mp);
  std::vector<int> expect;
  for (int f = 0; f < n - 1; f += stop_every) expect.push_back(f);  // the hands start at rest too
  EXPECT_EQ(c.keyframes[0], expect);
  EXPECT_EQ(c.keyframes[1], expect);
  // Eq. 1: both hands stop together, so MC_stop = 2 at each stop.
  for (int f : expect) EXPECT_NEAR(c.mc_stop[f], 2.0, 1e-6);
}

TEST(Motion, UnmappableSkeletonListsWhatIsMissing) {
  try {
    MotionParams mp;
    BvhClip c = parse_bvh(kTiny, "tiny.bvh");
    make_motion_clip(c, "tiny", 0, mp);
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("not found"), std::string::npos) << m;
    EXPECT_NE(m.find("left_wrist"), std::string::npos) << m;
  }
}

TEST(Motion, MixamoNamesAndZUpAreRecognised) {
  // The demo skeleton with Mixamo names, in inches, turned Z-up.
  auto lib = assets::make_demo_motion_library();
  BvhClip c = lib[0].bvh;
  for (auto& j : c.joints) {
    j.name = "mixamorig:" + j.name;
    j.offset = glm::dvec3(j.offset.x, -j.offset.z, j.offset.y) / 2.54;
    j.end_offset = glm::dvec3(j.end_offset.x, -j.end_offset.z, j.end_offset.y) / 2.54;
  }
  c.frames = 2;
  c.motion.assign(2 * c.channels, 0.0);
  c.motion[2] = c.motion[c.channels + 2] = 95 / 2.54;  // root height along Z
  BvhClip parsed = parse_bvh(format_bvh(c), "mixamo_zup.bvh");
  MotionClip m = make_motion_clip(parsed, "mixamo", 0, MotionParams{});
  EXPECT_TRUE(m.mapping.z_up);
  EXPECT_EQ(m.mapping.units, "inch");
  EXPECT_EQ(m.skeleton.joints[m.mapping.joint[kLWrist]].name, "mixamorig:LeftHand");
  EXPECT_EQ(m.skeleton.joints[m.mapping.clavicle[0]].name, "mixamorig:LeftShoulder");
  const Pose& p = m.poses[0];
  EXPECT_NEAR(p[kHead].y - p[kLAnkle].y, 1.54, 0.1);  // metres, standing up
  EXPECT_GT(p[kHips].y, 0.8);
}

TEST(Motion, UserMappingOverridesNames) {
  const std::string dir = test::temp_dir("mapping");
  { std::ofstream(dir + "/m.json") << R"({"left_wrist": "LeftForeArm"})"; }
  MotionParams mp;
  mp.mapping = read_mapping_file(dir + "/m.json");
  auto lib = assets::make_demo_motion_library();
  MotionClip c = make_motion_clip(lib[0].bvh, "x", 0, mp);
  EXPECT_EQ(c.skeleton.joints[c.mapping.joint[kLWrist]].name, "LeftForeArm");
  { std::ofstream(dir + "/bad.json") << R"({"elbow_of_doom": "X"})"; }
  EXPECT_THROW(read_mapping_file(dir + "/bad.json"), Error);
}

}  // namespace
}  // namespace dg
