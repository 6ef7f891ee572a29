#include "host/motion/body_model.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "host/util/error.h"

namespace dg {

const std::array<Link, kLinks> kModelLinks = {{
    {kHips, kChest}, {kChest, kNeck}, {kNeck, kHead},
    {kNeck, kLShoulder}, {kLShoulder, kLElbow}, {kLElbow, kLWrist},
    {kNeck, kRShoulder}, {kRShoulder, kRElbow}, {kRElbow, kRWrist},
    {kHips, kLThigh}, {kLThigh, kLKnee}, {kLKnee, kLAnkle}, {kLAnkle, kLToe},
    {kHips, kRThigh}, {kRThigh, kRKnee}, {kRKnee, kRAnkle}, {kRAnkle, kRToe},
}};

const std::array<float, kLinks> kModelLinkRadius = {
    0.11f, 0.11f, 0.05f,
    0.06f, 0.045f, 0.045f,
    0.06f, 0.045f, 0.045f,
    0.06f, 0.045f, 0.045f, 0.045f,
    0.06f, 0.045f, 0.045f, 0.045f,
};

const std::array<const char*, kModelJoints> kModelJointNames = {
    "hips", "chest", "neck", "head", "left_shoulder", "left_elbow", "left_wrist", "right_shoulder", "right_elbow",
    "right_wrist", "left_thigh", "left_knee", "left_ankle", "left_toe", "right_thigh", "right_knee", "right_ankle",
    "right_toe"};

namespace {

std::string normalise(const std::string& name) {
  std::string s;
  for (unsigned char c : name)
    if (std::isalnum(c)) s += static_cast<char>(std::tolower(c));
  for (const char* prefix : {"mixamorig", "ccbase", "bip01", "bip001", "joint"})
    if (s.rfind(prefix, 0) == 0 && s.size() > std::strlen(prefix)) s = s.substr(std::strlen(prefix));
  return s;
}

// Candidate base names per model joint, in priority order. Sided joints expand to
// left<X>, l<X>, <X>l, <X>left (and right/r).
struct Candidates {
  bool sided;
  std::vector<std::string> names;
};

std::vector<std::string> expand(const Candidates& c, char side) {
  if (!c.sided) return c.names;
  const std::string full = side == 'l' ? "left" : "right";
  const std::string s(1, side);
  std::vector<std::string> out;
  for (auto& n : c.names)
    for (auto& v : {full + n, s + n, n + s, n + full}) out.push_back(v);
  return out;
}

const Candidates& candidates(int model) {
  static const Candidates hips{false, {"hips", "hip", "pelvis", "root"}};
  static const Candidates chest{false, {"chest2", "spine4", "spine3", "spine2", "spine02", "chest", "spine1", "spine01", "upperchest", "spine"}};
  static const Candidates neck{false, {"neck", "necktwist01", "lowerneck", "neck1", "neck01"}};
  static const Candidates head{false, {"head"}};
  static const Candidates shoulder{true, {"arm", "upperarm", "shoulder"}};
  static const Candidates elbow{true, {"forearm", "lowerarm", "elbow"}};
  static const Candidates wrist{true, {"wrist", "hand"}};
  static const Candidates thigh{true, {"upleg", "thigh", "upperleg", "hip"}};
  static const Candidates knee{true, {"leg", "knee", "calf", "lowerleg", "shin"}};
  static const Candidates ankle{true, {"foot", "ankle"}};
  static const Candidates toe{true, {"toebase", "toe", "toes"}};
  switch (model) {
    case kHips: return hips;
    case kChest: return chest;
    case kNeck: return neck;
    case kHead: return head;
    case kLShoulder: case kRShoulder: return shoulder;
    case kLElbow: case kRElbow: return elbow;
    case kLWrist: case kRWrist: return wrist;
    case kLThigh: case kRThigh: return thigh;
    case kLKnee: case kRKnee: return knee;
    case kLAnkle: case kRAnkle: return ankle;
    default: return toe;
  }
}

char side_of(int model) {
  if (model >= kLShoulder && model <= kLWrist) return 'l';
  if (model >= kRShoulder && model <= kRWrist) return 'r';
  if (model >= kLThigh && model <= kLToe) return 'l';
  if (model >= kRThigh) return 'r';
  return 0;
}

bool is_ancestor(const BvhClip& clip, int a, int b) {
  for (int j = b; j >= 0; j = clip.joints[j].parent)
    if (j == a) return true;
  return false;
}

}  // namespace

std::map<std::string, std::string> read_mapping_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw input_error(path + ": cannot open the mapping file");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw input_error(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw input_error(path + ": the mapping must be a JSON object {\"model_joint\": \"bvh_joint\"}");
  std::map<std::string, std::string> m;
  for (auto& [k, v] : j.items()) {
    if (!v.is_string()) throw input_error(path + ": the value of '" + k + "' must be a joint name string");
    bool known = k == "left_clavicle" || k == "right_clavicle";
    for (auto* n : kModelJointNames) known |= k == n;
    if (!known) throw input_error(path + ": '" + k + "' is not a model joint (see dancegraph motion --help)");
    m[k] = v.get<std::string>();
  }
  return m;
}

SkeletonMapping map_skeleton(const BvhClip& clip, const std::map<std::string, std::string>& overrides,
                             const std::string& units) {
  SkeletonMapping m;
  m.joint.fill(-1);
  std::vector<bool> used(clip.joints.size(), false);
  std::vector<std::string> norm(clip.joints.size());
  for (size_t i = 0; i < clip.joints.size(); ++i) norm[i] = normalise(clip.joints[i].name);
  auto find_override = [&](const std::string& key) -> int {
    auto it = overrides.find(key);
    if (it == overrides.end()) return -2;
    const int j = clip.find(it->second);
    if (j < 0) throw input_error(clip.path + ": the mapping names joint '" + it->second + "' for " + key + ", which the skeleton lacks");
    return j;
  };
  auto pick = [&](const std::vector<std::string>& names) {
    for (auto& n : names)
      for (size_t i = 0; i < norm.size(); ++i)
        if (!used[i] && norm[i] == n) return static_cast<int>(i);
    return -1;
  };
  // Clavicles first, so that a MotionBuilder "LeftShoulder" (a clavicle) is not taken for the arm.
  for (int side = 0; side < 2; ++side) {
    const char s = side ? 'r' : 'l';
    int j = find_override(side ? "right_clavicle" : "left_clavicle");
    if (j == -2) j = pick(expand({true, {"collar", "clavicle"}}, s));
    if (j == -1) {
      // A MotionBuilder-style "LeftShoulder" is a clavicle when the skeleton also has "LeftArm".
      const int arm = pick(expand({true, {"arm", "upperarm"}}, s));
      if (arm >= 0) j = pick(expand({true, {"shoulder"}}, s));
    }
    if (j >= 0) used[j] = true;
    m.clavicle[side] = j;
  }
  for (int k = 0; k < kModelJoints; ++k) {
    int j = find_override(kModelJointNames[k]);
    if (j == -2) j = pick(expand(candidates(k), side_of(k)));
    if (j >= 0) used[j] = true;
    m.joint[k] = j;
  }
  // Hips: the root when nothing matched.
  if (m.joint[kHips] < 0) m.joint[kHips] = 0;
  std::string missing;
  for (int k = 0; k < kModelJoints; ++k)
    if (m.joint[k] < 0) missing += std::string(missing.empty() ? "" : ", ") + kModelJointNames[k];
  if (!missing.empty())
    throw input_error(clip.path + ": cannot map the skeleton to the body model; not found: " + missing +
                      " (give a --mapping JSON file: {\"model_joint\": \"bvh_joint\"})");
  // The shoulder links start at the neck geometrically; in many skeletons the arms hang from the
  // chest instead, so for them only the chest must be an ancestor.
  for (auto& l : kModelLinks) {
    const int from = l.from == kNeck && (l.to == kLShoulder || l.to == kRShoulder) ? m.joint[kChest] : m.joint[l.from];
    if (!is_ancestor(clip, from, m.joint[l.to]))
      throw input_error(clip.path + ": mapped joint " + clip.joints[m.joint[l.to]].name + " (" + kModelJointNames[l.to] +
                        ") is not below " + clip.joints[m.joint[l.from]].name + " (" + kModelJointNames[l.from] +
                        ") in the hierarchy; fix the mapping");
  }

  // Up axis and units from the rest pose.
  std::vector<glm::dmat4> world;
  forward_kinematics(clip, 0, world, true);
  // Offsets so large that the rest pose overflows: refused, naming the first such joint.
  for (size_t j = 0; j < world.size(); ++j)
    if (!std::isfinite(glm::length(glm::dvec3(world[j][3]) - glm::dvec3(world[0][3]))))
      throw input_error(clip.path + ": joint " + clip.joints[j].name +
                        " lies a non-finite distance from the root in the rest pose (its offsets overflow): an implausible skeleton");
  auto pos = [&](int k) { return glm::dvec3(world[m.joint[k]][3]); };
  const glm::dvec3 up = pos(kHead) - pos(kHips);
  m.z_up = std::abs(up.z) > std::abs(up.y) && std::abs(up.z) > std::abs(up.x);
  const double chain = glm::length(pos(kChest) - pos(kHips)) + glm::length(pos(kNeck) - pos(kChest)) +
                       glm::length(pos(kHead) - pos(kNeck)) + glm::length(pos(kLKnee) - pos(kLThigh)) +
                       glm::length(pos(kLAnkle) - pos(kLKnee));
  struct Unit { const char* name; double scale; };
  static const Unit kUnits[] = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"inch", 0.0254}, {"cmu", 0.056444}};
  if (!units.empty()) {
    bool ok = false;
    for (auto& u : kUnits)
      if (units == u.name) m.scale = u.scale, m.units = u.name, ok = true;
    if (!ok) throw usage_error("--units must be one of m, cm, mm, inch, cmu (not '" + units + "')");
  } else {
    if (!(chain > 0)) throw input_error(clip.path + ": the skeleton has zero size");
    double best = 1e300;
    for (auto& u : kUnits) {
      const double err = std::abs(std::log(chain * u.scale / 1.25));
      if (err < best) best = err, m.scale = u.scale, m.units = u.name;
    }
  }
  return m;
}

glm::dvec3 to_world(const SkeletonMapping& m, const glm::dvec3& p) {
  const glm::dvec3 q = m.z_up ? glm::dvec3(p.x, p.z, -p.y) : p;
  return q * m.scale;
}
glm::dvec3 from_world(const SkeletonMapping& m, const glm::dvec3& w) {
  const glm::dvec3 q = w / m.scale;
  return m.z_up ? glm::dvec3(q.x, -q.z, q.y) : q;
}

double yaw_of(const glm::dmat3& R) { return std::atan2(R[1].x, R[1].z); }

glm::dmat3 yaw_matrix(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return glm::dmat3(glm::dvec3(c, 0, -s), glm::dvec3(0, 1, 0), glm::dvec3(s, 0, c));
}

glm::dmat3 heading_free(const glm::dmat3& R) { return yaw_matrix(-yaw_of(R)) * R; }

double tilt_cosine_between_heading_free(const glm::dmat3& a, const glm::dmat3& b) {
  const glm::dmat3 d = glm::transpose(a) * b;
  return std::clamp((d[0][0] + d[1][1] + d[2][2] - 1) / 2, -1.0, 1.0);
}

double tilt_between_heading_free(const glm::dmat3& a, const glm::dmat3& b) {
  return std::acos(tilt_cosine_between_heading_free(a, b));
}

double tilt_angle(const glm::dmat3& Ra, const glm::dmat3& Rb) {
  return tilt_between_heading_free(heading_free(Ra), heading_free(Rb));
}

BodyFrame body_frame(const glm::dvec3* j) {
  BodyFrame b;
  b.t = j[kHips];
  glm::dvec3 z = j[kChest] - j[kHips];
  if (glm::length(z) < 1e-9) z = {0, 1, 0};
  z = glm::normalize(z);
  glm::dvec3 lat = j[kLThigh] - j[kRThigh];
  lat -= z * glm::dot(lat, z);
  if (glm::length(lat) < 1e-9) {
    lat = glm::dvec3(1, 0, 0) - z * z.x;
    if (glm::length(lat) < 1e-9) lat = {0, 0, 1};
  }
  lat = glm::normalize(lat);
  const glm::dvec3 y = glm::normalize(glm::cross(lat, z));
  const glm::dvec3 x = glm::cross(y, z);
  b.R = glm::dmat3(x, y, z);
  return b;
}

}  // namespace dg
