// The body model and the motion features.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <filesystem>
#include <fstream>

#include "assets/demo_motion.h"
#include "host/util/error.h"
#include "host/io/bvh.h"
#include "host/motion/foot_contacts.h"
#include "host/motion/motion.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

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

// Takes that do not share a floor are put on one: a clip raised 10 cm in its file loads to the
// same poses, and every real clip's feet stand on y = 0 (before, the dance clips' ankle floors lay
// between -0.92 and -0.99 m, and a dance sank or floated by the difference from clip to clip).
TEST(Motion, EveryClipStandsOnTheGroundWhereverItsTakePutTheFloor) {
  auto lib = assets::make_demo_motion_library();
  BvhClip raised = lib[0].bvh;
  ASSERT_EQ(raised.joints[0].channels[1], BvhChannel::Yposition);
  const MotionClip before = make_motion_clip(raised, "before", 0, MotionParams{});
  for (int64_t f = 0; f < raised.frames; ++f) raised.motion[f * raised.channels + 1] += 0.1 / before.mapping.scale;
  const MotionClip after = make_motion_clip(raised, "after", 0, MotionParams{});
  ASSERT_EQ(before.size(), after.size());
  for (size_t f = 0; f < before.size(); ++f)
    for (int k = 0; k < kModelJoints; ++k) ASSERT_NEAR(glm::length(before.poses[f][k] - after.poses[f][k]), 0.0, 1e-9) << f;
  auto ground = [](const MotionClip& c) {
    double lo = 1e300;
    for (int joint : {kLAnkle, kRAnkle, kLToe, kRToe}) lo = std::min(lo, floor_height(c.poses, joint));
    return lo;
  };
  EXPECT_NEAR(ground(before), 0.0, 1e-9);
  DG_REQUIRE_DATA(data);
  for (const char* name : {"005_06", "005_13"})
    EXPECT_NEAR(ground(load_motion_clip(data + "/bvh/cmu_05_dance_cc/" + name + ".bvh", MotionParams{})), 0.0, 1e-9) << name;
}

TEST(Motion, ResamplingKeepsDurationAcrossFrameRates) {
  DG_REQUIRE_DATA(data);
  // 120 fps and 60 fps sources land on the same 30 fps grid, with the same duration.
  MotionClip a = load_motion_clip(data + "/bvh/cmu_mb_friendly/01_01.bvh", MotionParams{});
  EXPECT_NEAR(a.duration(), (2752 - 1) / 120.0, 1.0 / 30);
  MotionClip b = load_motion_clip(data + "/bvh/cmu_05_dance_cc/005_02.bvh", MotionParams{});
  EXPECT_NEAR(b.duration(), (562 - 1) / 60.0, 1.0 / 30);
}

// Eq. 1 and 2 summed over a window of keyframes that moves with the frame give, bit for bit, the
// sums over every keyframe (terms beyond 5 sigma are left out in both), on a real 63 s dance.
TEST(Motion, StopAndIntensityFeaturesSumTheKeyframesInReach) {
  DG_REQUIRE_DATA(data);
  const MotionParams p;
  const MotionClip c = load_motion_clip(data + "/bvh/bandai_namco_ds1/dataset-1_dance-short_normal_001.bvh", p);
  const double s1 = p.sigma1 * c.fps, s2 = p.sigma2 * c.fps;
  ASSERT_GT(c.keyframes[0].size() + c.keyframes[1].size(), 20u);
  std::vector<double> stop(c.size(), 0.0), intensity(c.size(), 0.0);
  for (int h = 0; h < 2; ++h) {
    const auto& kf = c.keyframes[h];
    for (size_t f = 0; f < c.size(); ++f) {
      double st = 0, in = 0;
      for (size_t j = 0; j < kf.size(); ++j) {
        const double d = double(f) - kf[j];
        if (std::abs(d) < 5 * s1) st += c.stop_strength[h][j] * std::exp(-d * d / (s1 * s1));
        if (j + 1 < kf.size()) {
          const double e = double(f) - 0.5 * (kf[j] + kf[j + 1]);
          const double vmax = *std::max_element(c.hand_speed[h].begin() + kf[j], c.hand_speed[h].begin() + kf[j + 1] + 1);
          if (std::abs(e) < 5 * s2) in += vmax * std::exp(-e * e / (s2 * s2));
        }
      }
      stop[f] += st;
      intensity[f] += in;
    }
  }
  for (size_t f = 0; f < c.size(); ++f) {
    ASSERT_EQ(c.mc_stop[f], stop[f]) << f;
    ASSERT_EQ(c.mc_intensity[f], intensity[f]) << f;
  }
}

TEST(Motion, KeyframesAreTheKnownStops) {
  // The demo clips stop both hands at every key pose (minimum-jerk trajectories).
  MotionParams mp;
  mp.hand_smooth = 0;
  for (auto& dc : assets::make_demo_motion_library()) {
    if (dc.name != "wave_slow") continue;
    MotionClip c = make_motion_clip(dc.bvh, dc.name, 0, mp);
    // A keyframe is a moving hand that stops and moves on. In this clip a hand does so at every
    // interior key pose but the one at 2 s (frame 60), where the left arm comes to rest and the
    // right one starts from rest; the first and last poses start and end at rest.
    std::set<int> found;
    for (int h = 0; h < 2; ++h)
      for (int kf : c.keyframes[h]) {
        bool on_key = false;
        for (double t : dc.key_times) on_key |= std::abs(kf - t * c.fps) <= 1;
        EXPECT_TRUE(on_key) << "hand " << h << ": keyframe at frame " << kf << " is no key pose";
        found.insert(static_cast<int>(std::lround(kf / 30.0)) * 30);
      }
    EXPECT_EQ(found, (std::set<int>{30, 90, 120, 150, 180, 210}));
    // MC_stop peaks at keyframes, weighted by the speed each stop stopped; MC_intensity is
    // positive between them.
    for (size_t j = 0; j < c.keyframes[0].size(); ++j) {
      EXPECT_GE(c.stop_strength[0][j], mp.stop_prominence);
      EXPECT_GE(c.mc_stop[c.keyframes[0][j]], c.stop_strength[0][j] * 0.99);
    }
    double mi = 0;
    for (double v : c.mc_intensity) mi = std::max(mi, v);
    EXPECT_GT(mi, 0.1);
  }
}

TEST(Motion, SyntheticStopsGiveExactlyThoseKeyframes) {
  // A hand that moves with speed |sin(pi t / T)| (stops every T seconds) in the body frame, by
  // `stroke` metres a swing (peaking at 1.1 h/s: a decisive stop, over stop-prominence).
  MotionClip c;
  c.fps = 30;
  const int n = 300;
  const int stop_every = 24;
  const double stroke = 0.9;
  for (int f = 0; f < n; ++f) {
    Pose p{};
    p[kHips] = {0, 1, 0};
    p[kChest] = {0, 1.5, 0};
    p[kHead] = {0, 1.75, 0};
    p[kLThigh] = {0.1, 0.95, 0};
    p[kRThigh] = {-0.1, 0.95, 0};
    p[kLAnkle] = {0.1, 0.1, 0};
    p[kRAnkle] = {-0.1, 0.1, 0};
    p[kLKnee] = {0.1, 0.5, 0};
    p[kRKnee] = {-0.1, 0.5, 0};
    p[kLElbow] = {0.4, 1.3, 0};
    p[kRElbow] = {-0.4, 1.3, 0};
    // Position: integral of |sin|, i.e. a cosine ramp between stops.
    const double phase = double(f % stop_every) / stop_every;
    const double cycles = f / stop_every;
    const double x = stroke * (cycles + (1 - std::cos(M_PI * phase)) / 2);
    p[kLWrist] = {0.5, 1.2 + x, 0};
    p[kRWrist] = {-0.5, 1.2 + x, 0};
    c.poses.push_back(p);
    c.frames.push_back(body_frame(p.data()));
  }
  MotionParams mp;
  mp.hand_smooth = 0;
  compute_motion_features(c, mp);
  // Every stop between two swings; not frame 0, where the hands start from rest.
  std::vector<int> expect;
  for (int f = stop_every; f < n - 1; f += stop_every) expect.push_back(f);
  EXPECT_NEAR(c.body_height, 1.65, 1e-9);
  ASSERT_EQ(c.keyframes[0], expect);
  ASSERT_EQ(c.keyframes[1], expect);
  // Eq. 1, weighted by the stop: the speed each hand stopped, in body heights per second. With
  // central differences at 30 fps the swing's peak speed is 15 stroke sin(pi/24) m/s and the
  // speed at the stop frame 15 stroke (1 - cos(pi/24)) m/s.
  const double stopped = 15 * stroke * (std::sin(M_PI / 24) - (1 - std::cos(M_PI / 24))) / 1.65;
  for (size_t j = 0; j < expect.size(); ++j) EXPECT_NEAR(c.stop_strength[0][j], stopped, 1e-9);
  for (size_t j = 0; j < expect.size(); ++j)
    EXPECT_NEAR(c.mc_stop[expect[j]], c.stop_strength[0][j] + c.stop_strength[1][j], 1e-6);
}

TEST(Motion, AFigureStandingWithMocapNoiseHasNoKeyframesUntilItDances) {
  // 3 s standing with 1 mm of positional noise, as mocap has, then 3 s of arm swings.
  MotionClip c;
  c.fps = 30;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.001);
  for (int f = 0; f < 180; ++f) {
    Pose p{};
    p[kHips] = {0, 1, 0};
    p[kChest] = {0, 1.5, 0};
    p[kHead] = {0, 1.75, 0};
    p[kLThigh] = {0.1, 0.95, 0}, p[kRThigh] = {-0.1, 0.95, 0};
    p[kLKnee] = {0.1, 0.5, 0}, p[kRKnee] = {-0.1, 0.5, 0};
    p[kLAnkle] = {0.1, 0.1, 0}, p[kRAnkle] = {-0.1, 0.1, 0};
    p[kLElbow] = {0.4, 1.3, 0}, p[kRElbow] = {-0.4, 1.3, 0};
    const double t = f / 30.0;
    const double swing = t < 3 ? 0.0 : 0.25 * (1 - std::cos(2 * M_PI * (t - 3) / 0.8));  // a stop every 0.4 s
    p[kLWrist] = {0.5, 1.2 + swing, 0};
    p[kRWrist] = {-0.5, 1.2 + swing, 0};
    for (auto& j : p) j += glm::dvec3(noise(rng), noise(rng), noise(rng));
    c.poses.push_back(p);
    c.frames.push_back(body_frame(p.data()));
  }
  compute_motion_features(c, MotionParams{});
  for (int h = 0; h < 2; ++h) {
    ASSERT_GE(c.keyframes[h].size(), 5u) << "hand " << h << ": the dancing part has stops";
    for (int f : c.keyframes[h]) EXPECT_GT(f, 90) << "hand " << h << ": a keyframe while standing, at frame " << f;
  }
  for (int f = 0; f < 85; ++f) EXPECT_LT(c.mc_stop[f], 1e-3) << f;
}

TEST(Motion, UnmappableSkeletonListsWhatIsMissing) {
  try {
    MotionParams mp;
    BvhClip c = parse_bvh(test::kTinyBvh, "tiny.bvh");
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

// A skeleton with 1e38 offsets, one joint thrown 1e38 away, a translation that overflows: each is
// refused, naming the file, the joint and the frame, instead of feeding garbage to the figures.
TEST(Motion, ImplausibleSkeletonsAreRefusedNamingTheJoint) {
  auto lib = assets::make_demo_motion_library();
  auto expect_refused = [](BvhClip c, const std::string& joint, const std::string& why) {
    try {
      BvhClip parsed = parse_bvh(format_bvh(c), "huge.bvh");
      make_motion_clip(parsed, "huge", 0, MotionParams{});
      FAIL() << "accepted an implausible skeleton (" << why << ")";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(e.kind(), ErrorKind::Input) << m;
      EXPECT_NE(m.find("huge.bvh"), std::string::npos) << m;
      EXPECT_NE(m.find("implausible skeleton"), std::string::npos) << m;
      EXPECT_NE(m.find("joint " + joint), std::string::npos) << m;
      EXPECT_NE(m.find(why), std::string::npos) << m;
    }
  };
  BvhClip all = lib[0].bvh;
  for (auto& j : all.joints) j.offset *= 1e38, j.end_offset *= 1e38;
  // Every offset 1e38: the kinematics overflow (or the skeleton is 1e35 m tall in millimetres).
  try {
    make_motion_clip(parse_bvh(format_bvh(all), "huge.bvh"), "huge", 0, MotionParams{});
    FAIL() << "accepted 1e38 offsets";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("implausible skeleton"), std::string::npos) << e.what();
  }
  BvhClip one = lib[0].bvh;
  const int hand = one.find("LeftHand");
  ASSERT_GE(hand, 0);
  one.joints[hand].offset *= 1e38;
  expect_refused(one, "LeftHand", "more than 100 m");
  BvhClip overflowing = lib[0].bvh;
  overflowing.joints[1].offset = glm::dvec3(1e308, 1e308, 0);
  expect_refused(overflowing, overflowing.joints[1].name, "non-finite");
  BvhClip flung = lib[0].bvh;
  flung.frames = 2;
  flung.motion.assign(2 * flung.channels, 0.0);
  flung.motion[flung.channels] = 1e300;  // the root's X in frame 1
  expect_refused(flung, flung.joints[0].name, "1000 km");
}

}  // namespace
}  // namespace dg
