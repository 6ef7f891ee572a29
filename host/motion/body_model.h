// The paper's body model (Fig. 4, Eq. 8): 18 model joints, 17 links between them, and the
// body-centre frame {R, t}. A skeleton's joints are mapped onto the model by name (CMU
// MotionBuilder/3dsMax, Character Creator, Bandai Namco, Cyprus, Mixamo), or by a user mapping.
#pragma once
#include <array>
#include <glm/glm.hpp>
#include <map>
#include <string>
#include <vector>

#include "host/io/bvh.h"

namespace dg {

enum ModelJoint : int {
  kHips, kChest, kNeck, kHead,
  kLShoulder, kLElbow, kLWrist, kRShoulder, kRElbow, kRWrist,
  kLThigh, kLKnee, kLAnkle, kLToe, kRThigh, kRKnee, kRAnkle, kRToe,
  kModelJoints
};
constexpr int kLinks = 17;
struct Link { ModelJoint from, to; };
extern const std::array<Link, kLinks> kModelLinks;
// The radius each link is drawn with (metres): the spine thick, shoulders and pelvis a little
// thicker than the limbs.
extern const std::array<float, kLinks> kModelLinkRadius;
extern const std::array<const char*, kModelJoints> kModelJointNames;
// The optional clavicle joints drive the shoulder links when a skeleton has them.
enum ClavicleIndex { kLClavicle = 0, kRClavicle = 1 };

struct SkeletonMapping {
  std::array<int, kModelJoints> joint{};  // BVH joint index of each model joint
  std::array<int, 2> clavicle{-1, -1};    // optional
  double scale = 1.0;                     // file units to metres
  std::string units;                      // "m", "cm", "inch", "cmu", "mm"
  bool z_up = false;                      // file is Z-up (converted to Y-up)
};

// Maps by name; `overrides` (model joint name -> BVH joint name) win. units: "" (detect from the
// skeleton's height) or one of m, cm, mm, inch, cmu. Throws dg::Error(Input) listing the model
// joints that could not be found.
SkeletonMapping map_skeleton(const BvhClip& clip, const std::map<std::string, std::string>& overrides,
                             const std::string& units);
std::map<std::string, std::string> read_mapping_file(const std::string& path);  // JSON object

// File coordinates -> world (metres, Y up).
glm::dvec3 to_world(const SkeletonMapping& m, const glm::dvec3& p);
glm::dvec3 from_world(const SkeletonMapping& m, const glm::dvec3& p);

// Body-centre frame from model joint positions: origin at the waist (hips), Z from waist to
// chest, Y frontal, X = Y x Z (the dancer's right). Columns of R are the axes in world.
struct BodyFrame {
  glm::dmat3 R{1.0};
  glm::dvec3 t{0.0};
};
BodyFrame body_frame(const glm::dvec3* joints);

// Heading: the yaw of the frontal axis R[1] about Y, and the rotation about Y by an angle.
double yaw_of(const glm::dmat3& R);
glm::dmat3 yaw_matrix(double a);
// The angle (rad) between two body frames once each one's heading is removed: how far the body
// tilts (bends, leans) from one to the other, whichever way it faces.
double tilt_angle(const glm::dmat3& Ra, const glm::dmat3& Rb);
// A body frame with its heading removed, and tilt_angle between two such (for callers that
// compare one frame with many).
glm::dmat3 heading_free(const glm::dmat3& R);
double tilt_between_heading_free(const glm::dmat3& a, const glm::dmat3& b);
double tilt_cosine_between_heading_free(const glm::dmat3& a, const glm::dmat3& b);  // its cosine

}  // namespace dg
