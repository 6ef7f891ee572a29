// BVH motion capture files: a streaming reader that real files pass (any channel order, 3 or 6
// channels on any joint, End Sites, CRLF, tabs, ".0083" frame times), a writer whose output
// reloads to the same values, and forward kinematics. Errors name the file and line.
#pragma once
#include <functional>
#include <glm/glm.hpp>
#include <string>
#include <vector>

namespace dg {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;
  glm::dvec3 offset{0.0};
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // index of its first value in a frame
  bool has_end_site = false;
  glm::dvec3 end_offset{0.0};
};

struct BvhClip {
  std::string path;
  std::vector<BvhJoint> joints;  // parents before children
  double frame_time = 0;
  int64_t frames = 0;
  int channels = 0;               // values per frame
  std::vector<double> motion;     // frames * channels
  std::vector<std::string> warnings;
  double fps() const { return frame_time > 0 ? 1.0 / frame_time : 0.0; }
  int find(const std::string& joint_name) const;
};

// Appends a joint whose rest rotation is the identity (a rig read with its rest rotations baked
// out): a root (parent < 0) gets position and rotation channels, any other joint Z, X, Y
// rotations. Returns its index.
int add_baked_joint(BvhClip& clip, const std::string& name, int parent, const glm::dvec3& offset);

BvhClip read_bvh(const std::string& path);            // throws dg::Error(Input) "file:line: problem"
BvhClip parse_bvh(const std::string& text, const std::string& name);  // the same, from memory
void write_bvh(const std::string& path, const BvhClip& clip);       // atomic; throws dg::Error(Output)
// The same, with each frame's channel values asked of `frame` as the frame is written, so that a
// long motion is never held: `clip` gives the hierarchy, the frame count and time; its motion is
// not read.
using BvhFrameFn = std::function<void(int64_t frame, double* values)>;
void write_bvh(const std::string& path, const BvhClip& clip, const BvhFrameFn& frame);
std::string format_bvh(const BvhClip& clip);

// World transforms of every joint at one frame (raw file units and axes). `rest` ignores the
// motion: all rotations zero, positions from OFFSETs.
void forward_kinematics(const BvhClip& clip, int64_t frame, std::vector<glm::dmat4>& world, bool rest = false);
// Local rotation of a joint from its channel values (in the listed order).
glm::dmat3 channel_rotation(const BvhJoint& j, const double* values);

}  // namespace dg
