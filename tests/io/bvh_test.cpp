// BVH reading and writing and forward kinematics.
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

std::string expect_bvh_error(const std::string& text, const std::string& needle) {
  try {
    parse_bvh(text, "bad.bvh");
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.bvh"), std::string::npos) << m;
    EXPECT_NE(m.find(needle), std::string::npos) << m;
    return m;
  }
  ADD_FAILURE() << "expected an error containing '" << needle << "'";
  return {};
}

TEST(Bvh, ParsesQuirksAndComputesForwardKinematics) {
  BvhClip c = parse_bvh(test::kTinyBvh, "tiny.bvh");
  ASSERT_EQ(c.joints.size(), 2u);
  EXPECT_EQ(c.frames, 2);
  EXPECT_NEAR(c.frame_time, 0.0333333, 1e-9);
  std::vector<glm::dmat4> w;
  forward_kinematics(c, 1, w);
  // Root at (1,2,3) rotated 90 degrees about Z: the chest offset (0,10,0) goes to (-10,0,0).
  EXPECT_NEAR(w[1][3].x, 1 - 10, 1e-9);
  EXPECT_NEAR(w[1][3].y, 2, 1e-9);
  EXPECT_NEAR(w[1][3].z, 3, 1e-9);
}

TEST(Bvh, RotationOrderIsTheListedOrder) {
  // Zrotation Xrotation Yrotation means R = Rz * Rx * Ry.
  BvhJoint j;
  j.channels = {BvhChannel::Zrotation, BvhChannel::Xrotation, BvhChannel::Yrotation};
  const double v[3] = {90, 90, 0};
  const glm::dmat3 R = channel_rotation(j, v);
  // Rz(90) * Rx(90) applied to +Y: Rx(90) takes +Y to +Z, Rz leaves +Z.
  const glm::dvec3 y = R * glm::dvec3(0, 1, 0);
  EXPECT_NEAR(y.z, 1, 1e-12);
}

TEST(Bvh, RoundTripIsExactToThePrintedPrecision) {
  auto lib = assets::make_demo_motion_library();
  const BvhClip& a = lib[0].bvh;
  const std::string text = format_bvh(a);
  BvhClip b = parse_bvh(text, "rt.bvh");
  ASSERT_EQ(a.frames, b.frames);
  ASSERT_EQ(a.channels, b.channels);
  for (size_t i = 0; i < a.motion.size(); ++i) ASSERT_NEAR(a.motion[i], b.motion[i], 5e-7) << i;
  EXPECT_EQ(format_bvh(b), text);  // a second pass changes nothing
}

TEST(Bvh, BadInputsNameTheFileAndLine) {
  expect_bvh_error("", "empty");
  expect_bvh_error(std::string("HIER\0ARCHY", 10), "binary");
  expect_bvh_error("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0", "end of file");
  expect_bvh_error("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nJOINT A\n{\nOFFSET 0 1 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n}\n", "no CHANNELS");
  std::string t(test::kTinyBvh);
  expect_bvh_error(t.substr(0, t.find("MOTION")) + "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9\n", "unbalanced");
  std::string few = t;
  few.replace(few.find("1 2 3 90"), 8, "1 2 90");
  expect_bvh_error(few, "frame 2 has 8 values, expected 9");
  std::string nan = t;
  nan.replace(nan.find("1 2 3 90"), 8, "1 2 nan 90");
  expect_bvh_error(nan, "non-finite");
  std::string text = t;
  text.replace(text.find("1 2 3 90"), 8, "1 2 x 90");
  expect_bvh_error(text, "not a number");
  std::string zero = t.substr(0, t.find("Frames:")) + "Frames: 0\nFrame Time: 0.1\n";
  expect_bvh_error(zero, "no motion frames");
  std::string trunc = t;
  trunc.replace(trunc.find("Frames: 2"), 9, "Frames: 9");
  expect_bvh_error(trunc, "truncated motion section");
  expect_bvh_error("MOTION\n", "not a BVH file");
  const std::string m = expect_bvh_error(few, ":");
  EXPECT_NE(m.find("bad.bvh:20:"), std::string::npos) << m;  // the line of the bad frame
}

TEST(Bvh, FrameCountOffByOneIsAWarning) {
  std::string t(test::kTinyBvh);
  t.replace(t.find("Frames: 2"), 9, "Frames: 3");
  BvhClip c = parse_bvh(t, "off.bvh");
  EXPECT_EQ(c.frames, 2);
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("declares 3"), std::string::npos);
}

}  // namespace
}  // namespace dg
