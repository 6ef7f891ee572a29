#include "host/synth/bvh_export.h"

#include <cmath>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/euler_angles.hpp>
#include <glm/gtx/quaternion.hpp>

namespace dg {
namespace {

// Local rotation -> the joint's rotation channel values (degrees), in its channel order.
void euler_from(const BvhJoint& j, const glm::dmat3& R, double* values) {
  std::string order;
  std::vector<int> idx;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    switch (j.channels[c]) {
      case BvhChannel::Xrotation: order += 'X', idx.push_back(static_cast<int>(c)); break;
      case BvhChannel::Yrotation: order += 'Y', idx.push_back(static_cast<int>(c)); break;
      case BvhChannel::Zrotation: order += 'Z', idx.push_back(static_cast<int>(c)); break;
      default: break;
    }
  }
  if (order.size() != 3) return;
  const glm::dmat4 M(R);
  double a = 0, b = 0, c = 0;
  if (order == "XYZ") glm::extractEulerAngleXYZ(M, a, b, c);
  else if (order == "XZY") glm::extractEulerAngleXZY(M, a, b, c);
  else if (order == "YXZ") glm::extractEulerAngleYXZ(M, a, b, c);
  else if (order == "YZX") glm::extractEulerAngleYZX(M, a, b, c);
  else if (order == "ZXY") glm::extractEulerAngleZXY(M, a, b, c);
  else if (order == "ZYX") glm::extractEulerAngleZYX(M, a, b, c);
  else return;
  values[idx[0]] = glm::degrees(a);
  values[idx[1]] = glm::degrees(b);
  values[idx[2]] = glm::degrees(c);
}

glm::dmat3 swing(const glm::dvec3& from, const glm::dvec3& to) {
  const double lf = glm::length(from), lt = glm::length(to);
  if (lf < 1e-12 || lt < 1e-12) return glm::dmat3(1.0);
  return glm::mat3_cast(glm::rotation(from / lf, to / lt));
}

bool has_position(const BvhJoint& j) {
  for (auto c : j.channels)
    if (c == BvhChannel::Xposition || c == BvhChannel::Yposition || c == BvhChannel::Zposition) return true;
  return false;
}

// What the retargeting needs of the source skeleton, computed once: which model joint each
// joint aims at, the rest pose and each aiming joint's offset to its target at rest.
struct Rig {
  const BvhClip& sk;
  const SkeletonMapping& m;
  int hips = 0;
  std::vector<int> aim;              // model joint each skeleton joint aims at, or -1
  std::vector<bool> above_hips;      // ancestors of the hips joint
  std::vector<glm::dmat4> rest;      // rest pose, file coordinates
  BodyFrame rest_body;
  std::vector<glm::dvec3> aim_vec;   // offset to the aimed-at joint, in the joint's rest frame
  int chest = -1;                    // the joint that aims at the neck: it also takes the shoulders' twist
  glm::dvec3 shoulder_line{0.0};     // right to left shoulder at rest, in that joint's rest frame
};

// The twist about `axis` that turns `from` onto `to`, both seen in the plane normal to it.
glm::dmat3 twist_about(const glm::dvec3& axis, glm::dvec3 from, glm::dvec3 to) {
  const double la = glm::length(axis);
  if (la < 1e-12) return glm::dmat3(1.0);
  const glm::dvec3 a = axis / la;
  from -= a * glm::dot(from, a);
  to -= a * glm::dot(to, a);
  if (glm::length(from) < 1e-12 || glm::length(to) < 1e-12) return glm::dmat3(1.0);
  const double angle = std::atan2(glm::dot(glm::cross(from, to), a), glm::dot(from, to));
  return glm::dmat3(glm::rotate(glm::dmat4(1.0), angle, a));
}

Rig make_rig(const MotionClip& src) {
  Rig r{src.skeleton, src.mapping};
  const BvhClip& sk = r.sk;
  const SkeletonMapping& m = r.m;
  const int nj = static_cast<int>(sk.joints.size());
  r.hips = m.joint[kHips];
  r.aim.assign(nj, -1);
  auto drive = [&](int joint, int target) {
    if (joint >= 0 && joint != r.hips && r.aim[joint] < 0) r.aim[joint] = target;
  };
  drive(m.joint[kChest], kNeck);
  drive(m.joint[kNeck], kHead);
  drive(m.clavicle[0], kLShoulder);
  drive(m.clavicle[1], kRShoulder);
  for (int side = 0; side < 2; ++side) {
    const int o = side ? kRShoulder - kLShoulder : 0;
    drive(m.joint[kLShoulder + o], kLElbow + o);
    drive(m.joint[kLElbow + o], kLWrist + o);
    const int q = side ? kRThigh - kLThigh : 0;
    drive(m.joint[kLThigh + q], kLKnee + q);
    drive(m.joint[kLKnee + q], kLAnkle + q);
    drive(m.joint[kLAnkle + q], kLToe + q);
  }
  r.above_hips.assign(nj, false);
  for (int j = sk.joints[r.hips].parent; j >= 0; j = sk.joints[j].parent) r.above_hips[j] = true;
  forward_kinematics(sk, 0, r.rest, true);
  Pose rest_model;
  for (int k = 0; k < kModelJoints; ++k) rest_model[k] = glm::dvec3(r.rest[m.joint[k]][3]);
  r.rest_body = body_frame(rest_model.data());
  r.aim_vec.assign(nj, glm::dvec3(0.0));
  for (int j = 0; j < nj; ++j)
    if (r.aim[j] >= 0)
      r.aim_vec[j] = glm::transpose(glm::dmat3(r.rest[j])) * (rest_model[r.aim[j]] - glm::dvec3(r.rest[j][3]));
  r.chest = m.joint[kChest] >= 0 && r.aim[m.joint[kChest]] == kNeck ? m.joint[kChest] : -1;
  if (r.chest >= 0)
    r.shoulder_line = glm::transpose(glm::dmat3(r.rest[r.chest])) * (rest_model[kLShoulder] - rest_model[kRShoulder]);
  return r;
}

// One frame: each joint, parents first, rotated so that it aims at its model joint (the twist
// about a link stays at the rest pose), the hips (or the root above them) placed on the target.
void retarget_frame(const Rig& r, const Pose& world, std::vector<glm::dmat3>& wr, std::vector<glm::dvec3>& wp,
                    double* values) {
  const BvhClip& sk = r.sk;
  const int nj = static_cast<int>(sk.joints.size()), hips = r.hips;
  Pose target;
  for (int k = 0; k < kModelJoints; ++k) target[k] = from_world(r.m, world[k]);
  const BodyFrame cur = body_frame(target.data());
  const glm::dmat3 delta = cur.R * glm::transpose(r.rest_body.R);
  for (int j = 0; j < nj; ++j) {
    const BvhJoint& jt = sk.joints[j];
    const int parent = jt.parent;
    const glm::dmat3 pr = parent >= 0 ? wr[parent] : glm::dmat3(1.0);
    const glm::dvec3 pp = parent >= 0 ? wp[parent] : glm::dvec3(0.0);
    glm::dvec3 local_t = jt.offset;
    glm::dmat3 world_r = pr;
    glm::dvec3 world_p = pp + pr * jt.offset;
    if (j == hips) {
      world_r = delta * glm::dmat3(r.rest[j]);
      world_p = target[kHips];
      local_t = glm::transpose(pr) * (world_p - pp);
      // Without position channels the root (the nearest ancestor with them) moves instead.
      if (!has_position(jt)) world_p = pp + pr * jt.offset;
    } else if (parent < 0 && !r.above_hips[j]) {
      world_p = jt.offset;
    } else if (parent < 0 && r.above_hips[j]) {
      // The root above the hips: placed so that the hips land on their target when the hips
      // joint itself has no position channels.
      if (!has_position(sk.joints[hips])) world_p = target[kHips] - (glm::dvec3(r.rest[hips][3]) - glm::dvec3(r.rest[j][3]));
      else world_p = glm::dvec3(r.rest[j][3]);
      local_t = world_p;
    }
    if (r.aim[j] >= 0) world_r = swing(world_r * r.aim_vec[j], target[r.aim[j]] - world_p) * world_r;
    // The chest also turns about the spine so that the shoulder line follows the target's: a swing
    // alone keeps the rest pose's twist, and an upper body that turns against the hips (as dancers'
    // do) would lose it.
    if (j == r.chest)
      world_r = twist_about(target[kNeck] - world_p, world_r * r.shoulder_line, target[kLShoulder] - target[kRShoulder]) * world_r;
    wr[j] = world_r;
    wp[j] = world_p;
    const glm::dmat3 local_r = glm::transpose(pr) * world_r;
    double* v = values + jt.first_channel;
    for (size_t c = 0; c < jt.channels.size(); ++c) {
      if (jt.channels[c] == BvhChannel::Xposition) v[c] = local_t.x;
      if (jt.channels[c] == BvhChannel::Yposition) v[c] = local_t.y;
      if (jt.channels[c] == BvhChannel::Zposition) v[c] = local_t.z;
    }
    euler_from(jt, local_r, v);
  }
}

}  // namespace

namespace {

// The dance's BVH without its motion: the skeleton's hierarchy, the frame count and time.
BvhClip dance_header(const MotionClip& src, size_t frames, double fps) {
  BvhClip out;
  out.path = "dance";
  out.joints = src.skeleton.joints;
  out.channels = src.skeleton.channels;
  out.frame_time = 1.0 / fps;
  out.frames = static_cast<int64_t>(frames);
  return out;
}

// The header a dance's BVH file carries. A root's position channels place it, and readers
// differ on whether they add its OFFSET to them (three.js's BVHLoader does: a CC take's root,
// OFFSET 105 cm, floated a metre above the floor there) or put them in its place (as read_bvh
// does); with a zero OFFSET both read the same pose. (The glTF keeps the offset as its rest pose.)
// It holds everything but the motion, which the writer takes frame by frame.
BvhClip file_header(const BvhClip& dance) {
  BvhClip out;
  out.path = dance.path;
  out.joints = dance.joints;
  out.frame_time = dance.frame_time;
  out.frames = dance.frames;
  out.channels = dance.channels;
  for (BvhJoint& j : out.joints)
    if (j.parent < 0 && has_position(j)) j.offset = glm::dvec3(0.0);
  return out;
}

}  // namespace

void write_dance_bvh(const std::string& path, const BvhClip& dance) {
  write_bvh(path, file_header(dance), [&](int64_t f, double* values) {
    std::copy_n(dance.motion.data() + f * dance.channels, dance.channels, values);
  });
}

BvhClip retarget_to_bvh(const MotionClip& src, const FrameStore& frames, double fps) {
  const Rig rig = make_rig(src);
  BvhClip out = dance_header(src, frames.size(), fps);
  out.motion.assign(out.frames * out.channels, 0.0);
  std::vector<glm::dmat3> wr(out.joints.size());
  std::vector<glm::dvec3> wp(out.joints.size());
  for (int64_t f = 0; f < out.frames; ++f) retarget_frame(rig, frames[f].joints, wr, wp, out.motion.data() + f * out.channels);
  return out;
}

void play_on_skeleton(const MotionClip& src, FrameStore& frames) {
  const Rig rig = make_rig(src);
  std::vector<glm::dmat3> wr(src.skeleton.joints.size());
  std::vector<glm::dvec3> wp(src.skeleton.joints.size());
  std::vector<double> values(src.skeleton.channels);
  for (size_t i = 0; i < frames.size(); ++i) {
    OutputFrame& f = frames[i];
    retarget_frame(rig, f.joints, wr, wp, values.data());
    for (int k = 0; k < kModelJoints; ++k) f.joints[k] = to_world(src.mapping, wp[src.mapping.joint[k]]);
    f.body = body_frame(f.joints.data());
  }
}

void write_retargeted_bvh(const std::string& path, const MotionClip& src, const FrameStore& frames, double fps) {
  const Rig rig = make_rig(src);
  const BvhClip header = file_header(dance_header(src, frames.size(), fps));
  std::vector<glm::dmat3> wr(header.joints.size());
  std::vector<glm::dvec3> wp(header.joints.size());
  write_bvh(path, header, [&](int64_t f, double* values) {
    std::fill_n(values, header.channels, 0.0);
    retarget_frame(rig, frames[f].joints, wr, wp, values);
  });
}

}  // namespace dg
