#include "host/synth/bvh_export.h"

#include <cmath>
#define GLM_ENABLE_EXPERIMENTAL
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

}  // namespace

BvhClip retarget_to_bvh(const MotionClip& src, const std::vector<OutputFrame>& frames, double fps) {
  const BvhClip& sk = src.skeleton;
  const SkeletonMapping& m = src.mapping;
  BvhClip out;
  out.path = "dance";
  out.joints = sk.joints;
  out.channels = sk.channels;
  out.frame_time = 1.0 / fps;
  out.frames = static_cast<int64_t>(frames.size());
  out.motion.assign(out.frames * out.channels, 0.0);
  const int nj = static_cast<int>(sk.joints.size());
  const int hips = m.joint[kHips];

  // Which model joint each skeleton joint aims at.
  std::vector<int> aim(nj, -1);
  auto drive = [&](int joint, int target) {
    if (joint >= 0 && joint != hips && aim[joint] < 0) aim[joint] = target;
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
  std::vector<bool> above_hips(nj, false);
  for (int j = sk.joints[hips].parent; j >= 0; j = sk.joints[j].parent) above_hips[j] = true;
  auto has_position = [&](int j) {
    for (auto c : sk.joints[j].channels)
      if (c == BvhChannel::Xposition || c == BvhChannel::Yposition || c == BvhChannel::Zposition) return true;
    return false;
  };
  // Rest pose in file coordinates.
  std::vector<glm::dmat4> rest;
  forward_kinematics(sk, 0, rest, true);
  Pose rest_model;
  for (int k = 0; k < kModelJoints; ++k) rest_model[k] = glm::dvec3(rest[m.joint[k]][3]);
  const BodyFrame rest_body = body_frame(rest_model.data());
  // Offset of a model joint from the joint that aims at it, in the aiming joint's rest frame.
  std::vector<glm::dvec3> aim_vec(nj, glm::dvec3(0.0));
  for (int j = 0; j < nj; ++j)
    if (aim[j] >= 0)
      aim_vec[j] = glm::transpose(glm::dmat3(rest[j])) * (rest_model[aim[j]] - glm::dvec3(rest[j][3]));

  std::vector<glm::dmat3> wr(nj);
  std::vector<glm::dvec3> wp(nj);
  for (int64_t f = 0; f < out.frames; ++f) {
    Pose target;
    for (int k = 0; k < kModelJoints; ++k) target[k] = from_world(m, frames[f].joints[k]);
    const BodyFrame cur = body_frame(target.data());
    const glm::dmat3 delta = cur.R * glm::transpose(rest_body.R);
    double* values = out.motion.data() + f * out.channels;
    for (int j = 0; j < nj; ++j) {
      const BvhJoint& jt = sk.joints[j];
      const int parent = jt.parent;
      const glm::dmat3 pr = parent >= 0 ? wr[parent] : glm::dmat3(1.0);
      const glm::dvec3 pp = parent >= 0 ? wp[parent] : glm::dvec3(0.0);
      glm::dvec3 local_t = jt.offset;
      glm::dmat3 world_r = pr;
      glm::dvec3 world_p = pp + pr * jt.offset;
      if (j == hips) {
        world_r = delta * glm::dmat3(rest[j]);
        world_p = target[kHips];
        local_t = glm::transpose(pr) * (world_p - pp);
        if (!has_position(j)) {
          // Move the root (the nearest ancestor with position channels) instead.
          world_p = pp + pr * jt.offset;
        }
      } else if (parent < 0 && !above_hips[j]) {
        world_p = jt.offset;
      } else if (parent < 0 && above_hips[j]) {
        // The root above the hips: placed so that the hips land on their target when the hips
        // joint itself has no position channels.
        if (!has_position(hips)) {
          glm::dvec3 rel = glm::dvec3(rest[hips][3]) - glm::dvec3(rest[j][3]);
          world_p = target[kHips] - rel;
        } else {
          world_p = glm::dvec3(rest[j][3]);
        }
        local_t = world_p;
      }
      if (aim[j] >= 0) {
        const glm::dvec3 now = world_r * aim_vec[j];
        world_r = swing(now, target[aim[j]] - world_p) * world_r;
      }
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
  return out;
}

}  // namespace dg
