#include "assets/demo_motion.h"

#include <algorithm>
#include <cmath>

namespace dg::assets {

namespace {

// A key pose by a few degrees of freedom (degrees, centimetres).
struct KeyPose {
  double x = 0, z = 0, yaw = 0, drop = 0;      // root
  double lean_side = 0, lean_fwd = 0, twist = 0;  // spine
  double nod = 0;
  double l_raise = -75, l_fwd = 0, l_elbow = 10;  // left arm: raise from T-pose (up +), forward, elbow
  double r_raise = -75, r_fwd = 0, r_elbow = 10;
  double l_hip = 0, l_knee = 0, r_hip = 0, r_knee = 0, l_side = 0, r_side = 0;
};

KeyPose lerp(const KeyPose& a, const KeyPose& b, double s) {
  KeyPose o;
  const double* pa = &a.x;
  const double* pb = &b.x;
  double* po = &o.x;
  for (size_t i = 0; i < sizeof(KeyPose) / sizeof(double); ++i) po[i] = pa[i] + (pb[i] - pa[i]) * s;
  return o;
}

// Minimum-jerk time law: zero velocity and acceleration at both key poses.
double min_jerk(double t) { return t * t * t * (10 - 15 * t + 6 * t * t); }

BvhJoint joint(const std::string& name, int parent, glm::dvec3 offset, bool root = false) {
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  if (root) j.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
  for (auto c : {BvhChannel::Zrotation, BvhChannel::Xrotation, BvhChannel::Yrotation}) j.channels.push_back(c);
  return j;
}

BvhClip skeleton() {
  BvhClip c;
  auto add = [&](BvhJoint j) {
    j.first_channel = c.channels;
    c.channels += static_cast<int>(j.channels.size());
    c.joints.push_back(j);
    return static_cast<int>(c.joints.size()) - 1;
  };
  const int hips = add(joint("Hips", -1, {0, 95, 0}, true));
  const int spine = add(joint("Spine", hips, {0, 10, 0}));
  const int chest = add(joint("Chest", spine, {0, 20, 0}));
  const int neck = add(joint("Neck", chest, {0, 22, 0}));
  const int head = add(joint("Head", neck, {0, 10, 2}));
  c.joints[head].has_end_site = true;
  c.joints[head].end_offset = {0, 16, 0};
  for (int side = 0; side < 2; ++side) {
    const double s = side ? -1 : 1;
    const std::string L = side ? "Right" : "Left";
    const int clav = add(joint(L + "Shoulder", chest, {s * 3, 19, 0}));
    const int arm = add(joint(L + "Arm", clav, {s * 15, 0, 0}));
    const int fore = add(joint(L + "ForeArm", arm, {s * 28, 0, 0}));
    const int hand = add(joint(L + "Hand", fore, {s * 25, 0, 0}));
    c.joints[hand].has_end_site = true;
    c.joints[hand].end_offset = {s * 10, 0, 0};
    (void)fore;
  }
  for (int side = 0; side < 2; ++side) {
    const double s = side ? -1 : 1;
    const std::string L = side ? "Right" : "Left";
    const int up = add(joint(L + "UpLeg", hips, {s * 9, -5, 0}));
    const int leg = add(joint(L + "Leg", up, {0, -42, 0}));
    const int foot = add(joint(L + "Foot", leg, {0, -42, 0}));
    const int toe = add(joint(L + "ToeBase", foot, {0, -6, 12}));
    c.joints[toe].has_end_site = true;
    c.joints[toe].end_offset = {0, 0, 6};
  }
  return c;
}

// Channel values (Zrot Xrot Yrot per joint, root position first) of a key pose.
void write_pose(const BvhClip& sk, const KeyPose& p, double* v) {
  auto set = [&](const std::string& name, double z, double x, double y) {
    const int j = sk.find(name);
    double* q = v + sk.joints[j].first_channel + (j == 0 ? 3 : 0);
    q[0] = z, q[1] = x, q[2] = y;
  };
  // Knee bend from the drop keeps the feet near the floor (two 42 cm segments).
  const double bend = std::acos(std::clamp((84.0 - p.drop) / 84.0, 0.0, 1.0)) * 180 / M_PI;
  v[0] = p.x;
  v[1] = 95 - p.drop;
  v[2] = p.z;
  set("Hips", 0, 0, p.yaw);
  set("Spine", p.lean_side * 0.5, p.lean_fwd * 0.5, p.twist * 0.5);
  set("Chest", p.lean_side * 0.5, p.lean_fwd * 0.5, p.twist * 0.5);
  set("Neck", 0, p.nod * 0.5, 0);
  set("Head", 0, p.nod * 0.5, 0);
  set("LeftShoulder", 0, 0, 0);
  set("RightShoulder", 0, 0, 0);
  set("LeftArm", p.l_raise, 0, -p.l_fwd);
  set("LeftForeArm", 0, 0, -p.l_elbow);
  set("LeftHand", 0, 0, 0);
  set("RightArm", -p.r_raise, 0, p.r_fwd);
  set("RightForeArm", 0, 0, p.r_elbow);
  set("RightHand", 0, 0, 0);
  set("LeftUpLeg", -p.l_side, -(bend + p.l_hip), 0);
  set("LeftLeg", 0, 2 * bend + p.l_knee, 0);
  set("LeftFoot", 0, -bend, 0);
  set("LeftToeBase", 0, 0, 0);
  set("RightUpLeg", p.r_side, -(bend + p.r_hip), 0);
  set("RightLeg", 0, 2 * bend + p.r_knee, 0);
  set("RightFoot", 0, -bend, 0);
  set("RightToeBase", 0, 0, 0);
}

DemoClip make_clip(const std::string& name, const std::vector<KeyPose>& keys, double seconds_per_pose) {
  DemoClip c;
  c.name = name;
  c.bvh = skeleton();
  c.bvh.path = "demo:" + name;
  const double fps = 60;
  c.bvh.frame_time = 1.0 / fps;
  const double total = seconds_per_pose * (keys.size() - 1);
  c.bvh.frames = static_cast<int64_t>(std::lround(total * fps)) + 1;
  c.bvh.motion.assign(c.bvh.frames * c.bvh.channels, 0.0);
  for (size_t k = 0; k < keys.size(); ++k) c.key_times.push_back(k * seconds_per_pose);
  for (int64_t f = 0; f < c.bvh.frames; ++f) {
    const double t = f / fps;
    const size_t k = std::min(keys.size() - 2, static_cast<size_t>(t / seconds_per_pose));
    const double s = std::clamp((t - k * seconds_per_pose) / seconds_per_pose, 0.0, 1.0);
    write_pose(c.bvh, lerp(keys[k], keys[k + 1], min_jerk(s)), c.bvh.motion.data() + f * c.bvh.channels);
  }
  return c;
}

}  // namespace

std::vector<DemoClip> make_demo_motion_library() {
  const KeyPose N{};
  KeyPose up_l = N, up_r = N, both = N, out = N, fwd = N, clap = N, step_l = N, step_r = N, sway_l = N, sway_r = N, squat = N;
  up_l.l_raise = 65, up_l.l_elbow = 5, up_l.lean_side = -6;
  up_r.r_raise = 65, up_r.r_elbow = 5, up_r.lean_side = 6;
  both.l_raise = both.r_raise = 70, both.drop = 4, both.nod = -10;
  out.l_raise = out.r_raise = 0, out.l_elbow = out.r_elbow = 0;
  fwd.l_raise = fwd.r_raise = -10, fwd.l_fwd = fwd.r_fwd = 80, fwd.l_elbow = fwd.r_elbow = 20;
  clap = fwd, clap.l_fwd = clap.r_fwd = 100, clap.l_elbow = clap.r_elbow = 40, clap.drop = 6;
  step_l.x = 25, step_l.r_side = 8, step_l.l_knee = 15, step_l.lean_side = 5, step_l.l_raise = -40, step_l.r_raise = -40;
  step_r.x = -25, step_r.l_side = 8, step_r.r_knee = 15, step_r.lean_side = -5, step_r.l_raise = -40, step_r.r_raise = -40;
  sway_l.lean_side = 14, sway_l.x = 6, sway_l.l_raise = 20, sway_l.r_raise = -30, sway_l.twist = 10;
  sway_r.lean_side = -14, sway_r.x = -6, sway_r.r_raise = 20, sway_r.l_raise = -30, sway_r.twist = -10;
  squat.drop = 18, squat.l_raise = squat.r_raise = 10, squat.l_fwd = squat.r_fwd = 40, squat.lean_fwd = 12;
  auto yawed = [](KeyPose p, double yaw) {
    p.yaw = yaw;
    return p;
  };
  std::vector<DemoClip> lib;
  const std::vector<KeyPose> wave = {N, up_l, N, up_r, N, both, N, out, N};
  const std::vector<KeyPose> steps = {N, step_l, N, step_r, N, step_l, out, step_r, N};
  const std::vector<KeyPose> sway = {N, sway_l, sway_r, sway_l, sway_r, both, N};
  const std::vector<KeyPose> turn = {N, yawed(out, 90), yawed(N, 180), yawed(both, 270), yawed(N, 360)};
  const std::vector<KeyPose> punch = {N, fwd, clap, fwd, squat, both, N, fwd, N};
  lib.push_back(make_clip("wave_slow", wave, 1.0));
  lib.push_back(make_clip("wave_fast", wave, 0.5));
  lib.push_back(make_clip("steps_slow", steps, 1.0));
  lib.push_back(make_clip("steps_fast", steps, 0.5));
  lib.push_back(make_clip("sway_slow", sway, 1.0));
  lib.push_back(make_clip("sway_fast", sway, 0.5));
  lib.push_back(make_clip("turn_slow", turn, 1.0));
  lib.push_back(make_clip("turn_fast", turn, 0.5));
  lib.push_back(make_clip("punch_slow", punch, 1.0));
  lib.push_back(make_clip("punch_fast", punch, 0.5));
  return lib;
}

}  // namespace dg::assets
