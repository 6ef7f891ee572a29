#include "host/synth/gltf_export.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtx/matrix_decompose.hpp>
#include <glm/gtx/quaternion.hpp>

#include "host/io/gltf_rig.h"
#include "host/util/atomic_file.h"
#include "host/util/error.h"

namespace dg {
namespace {

constexpr double kStickHalfWidth = 0.025;  // m: the stick figure's boxes, 5 cm across
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// Appends raw data as its own buffer view (4-byte aligned) and an accessor over it.
class BufferWriter {
 public:
  explicit BufferWriter(tinygltf::Model& m) : m_(m) {
    if (m_.buffers.empty()) m_.buffers.resize(1);
  }
  int add(const void* data, size_t bytes, int component, int type, size_t count, int target = 0,
          std::vector<double> min = {}, std::vector<double> max = {}) {
    auto& buf = m_.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    view.target = target;
    buf.insert(buf.end(), static_cast<const unsigned char*>(data), static_cast<const unsigned char*>(data) + bytes);
    m_.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(m_.bufferViews.size() - 1);
    acc.componentType = component;
    acc.type = type;
    acc.count = count;
    acc.minValues = std::move(min);
    acc.maxValues = std::move(max);
    m_.accessors.push_back(acc);
    return static_cast<int>(m_.accessors.size() - 1);
  }
  int floats(const std::vector<float>& v, int type, size_t per, std::vector<double> min = {}, std::vector<double> max = {},
             int target = 0) {
    return add(v.data(), v.size() * sizeof(float), TINYGLTF_COMPONENT_TYPE_FLOAT, type, v.size() / per, target,
               std::move(min), std::move(max));
  }

 private:
  tinygltf::Model& m_;
};

// The dance's animation under construction: one time accessor (a key per output frame) shared by
// every sampler, LINEAR channels onto nodes, and quaternion tracks kept in one hemisphere from key
// to key so that interpolation takes the short way.
class DanceAnimation {
 public:
  DanceAnimation(BufferWriter& bw, const BvhClip& clip) {
    std::vector<float> times(static_cast<size_t>(clip.frames));
    for (int64_t k = 0; k < clip.frames; ++k) times[k] = static_cast<float>(double(k) * clip.frame_time);
    input_ = bw.floats(times, TINYGLTF_TYPE_SCALAR, 1, {0.0}, {double(times.back())});
    anim_.name = "dance";
  }
  void channel(int node, const char* path, int output) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input_;
    sampler.output = output;
    sampler.interpolation = "LINEAR";
    anim_.samplers.push_back(sampler);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim_.samplers.size() - 1);
    ch.target_node = node;
    ch.target_path = path;
    anim_.channels.push_back(ch);
  }
  static void push_rotation(std::vector<float>& track, glm::dquat q) {
    q = glm::normalize(q);
    if (track.size() >= 4) {
      const float* p = track.data() + track.size() - 4;
      if (q.x * p[0] + q.y * p[1] + q.z * p[2] + q.w * p[3] < 0) q = -q;
    } else if (q.w < 0) {
      q = -q;  // the first key in the hemisphere of the identity
    }
    track.insert(track.end(), {float(q.x), float(q.y), float(q.z), float(q.w)});
  }
  tinygltf::Animation take() { return std::move(anim_); }

 private:
  int input_ = -1;
  tinygltf::Animation anim_;
};

// A joint's local translation at a frame: its offset, with position channels in their place
// (as forward_kinematics reads them).
glm::dvec3 local_translation(const BvhJoint& j, const double* values) {
  glm::dvec3 t = j.offset;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    if (j.channels[c] == BvhChannel::Xposition) t.x = values[c];
    if (j.channels[c] == BvhChannel::Yposition) t.y = values[c];
    if (j.channels[c] == BvhChannel::Zposition) t.z = values[c];
  }
  return t;
}

bool has_channel(const BvhJoint& j, bool position) {
  for (auto c : j.channels) {
    const bool is_position = c == BvhChannel::Xposition || c == BvhChannel::Yposition || c == BvhChannel::Zposition;
    if (is_position == position) return true;
  }
  return false;
}

// Nodes: one per joint (rest translation = offset), then one per End Site.
void add_skeleton_nodes(tinygltf::Model& m, const BvhClip& clip, double s) {
  const size_t J = clip.joints.size();
  m.nodes.resize(J);
  for (size_t i = 0; i < J; ++i) {
    const BvhJoint& j = clip.joints[i];
    m.nodes[i].name = j.name;
    m.nodes[i].translation = {j.offset.x * s, j.offset.y * s, j.offset.z * s};
    if (j.parent >= 0) m.nodes[j.parent].children.push_back(static_cast<int>(i));
  }
  for (size_t i = 0; i < J; ++i) {
    const BvhJoint& j = clip.joints[i];
    if (!j.has_end_site) continue;
    tinygltf::Node end;
    end.name = j.name + "_End";
    end.translation = {j.end_offset.x * s, j.end_offset.y * s, j.end_offset.z * s};
    m.nodes.push_back(end);
    m.nodes[i].children.push_back(static_cast<int>(m.nodes.size() - 1));
  }
}

// The animation: a shared time accessor, a rotation sampler per rotating joint (quaternions kept
// in one hemisphere from frame to frame, so LINEAR interpolation takes the short way), and a
// translation sampler per joint with position channels.
void add_animation(tinygltf::Model& m, BufferWriter& bw, const BvhClip& clip, double s) {
  const int64_t n = clip.frames;
  DanceAnimation anim(bw, clip);
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    if (has_channel(j, false)) {
      std::vector<float> q;
      q.reserve(static_cast<size_t>(n) * 4);
      for (int64_t k = 0; k < n; ++k)
        DanceAnimation::push_rotation(q, glm::quat_cast(channel_rotation(j, clip.motion.data() + k * clip.channels + j.first_channel)));
      anim.channel(static_cast<int>(i), "rotation", bw.floats(q, TINYGLTF_TYPE_VEC4, 4));
    }
    if (has_channel(j, true)) {
      std::vector<float> t;
      t.reserve(static_cast<size_t>(n) * 3);
      for (int64_t k = 0; k < n; ++k) {
        const glm::dvec3 p = local_translation(j, clip.motion.data() + k * clip.channels + j.first_channel) * s;
        t.insert(t.end(), {float(p.x), float(p.y), float(p.z)});
      }
      anim.channel(static_cast<int>(i), "translation", bw.floats(t, TINYGLTF_TYPE_VEC3, 3));
    }
  }
  m.animations.push_back(anim.take());
}

// The stick figure: a box along every bone (joint to child, joint to End Site) in the rest pose,
// every vertex bound to the bone's joint alone, with the inverse bind matrices of the rest pose.
void add_stick_figure(tinygltf::Model& m, BufferWriter& bw, const BvhClip& clip, double s) {
  const size_t J = clip.joints.size();
  std::vector<glm::dmat4> rest;
  forward_kinematics(clip, 0, rest, true);
  for (auto& w : rest) w[3] = glm::dvec4(glm::dvec3(w[3]) * s, 1.0);
  std::vector<float> pos;
  std::vector<uint16_t> joints;
  std::vector<float> weights;
  std::vector<uint32_t> index;
  auto box = [&](const glm::dvec3& a, const glm::dvec3& b, size_t joint) {
    const glm::dvec3 d = b - a;
    if (glm::length(d) < 1e-3) return;
    const glm::dvec3 dir = glm::normalize(d);
    const glm::dvec3 helper = std::abs(dir.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(dir, helper)) * kStickHalfWidth, v = glm::cross(dir, u);
    const auto base = static_cast<uint32_t>(pos.size() / 3);
    for (const glm::dvec3& end : {a, b})
      for (const glm::dvec3& corner : {u + v, u - v, -u - v, -u + v}) {
        const glm::dvec3 p = end + corner;
        pos.insert(pos.end(), {float(p.x), float(p.y), float(p.z)});
        joints.insert(joints.end(), {static_cast<uint16_t>(joint), 0, 0, 0});
        weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      }
    // Four sides and two caps, counter-clockwise seen from outside.
    static const uint32_t faces[12][3] = {{0, 4, 5}, {0, 5, 1}, {1, 5, 6}, {1, 6, 2}, {2, 6, 7}, {2, 7, 3},
                                          {3, 7, 4}, {3, 4, 0}, {0, 1, 2}, {0, 2, 3}, {4, 7, 6}, {4, 6, 5}};
    for (const auto& f : faces) index.insert(index.end(), {base + f[0], base + f[1], base + f[2]});
  };
  for (size_t i = 0; i < J; ++i) {
    const BvhJoint& j = clip.joints[i];
    const glm::dvec3 at(rest[i][3]);
    if (j.parent >= 0) box(glm::dvec3(rest[j.parent][3]), at, static_cast<size_t>(j.parent));
    if (j.has_end_site) box(at, glm::dvec3(rest[i] * glm::dvec4(j.end_offset * s, 1.0)), i);
  }
  if (index.empty()) return;  // a skeleton of one point has no bones to draw
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  for (size_t k = 0; k < pos.size(); ++k) lo[k % 3] = std::min(lo[k % 3], double(pos[k])), hi[k % 3] = std::max(hi[k % 3], double(pos[k]));
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = bw.floats(pos, TINYGLTF_TYPE_VEC3, 3, lo, hi, kArrayBuffer);
  prim.attributes["JOINTS_0"] = bw.add(joints.data(), joints.size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                       TINYGLTF_TYPE_VEC4, joints.size() / 4, kArrayBuffer);
  prim.attributes["WEIGHTS_0"] = bw.floats(weights, TINYGLTF_TYPE_VEC4, 4, {}, {}, kArrayBuffer);
  prim.indices = bw.add(index.data(), index.size() * 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                        index.size(), kElementArrayBuffer);
  tinygltf::Material mat;
  mat.name = "dancer";
  mat.pbrMetallicRoughness.baseColorFactor = {0.9, 0.55, 0.2, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.8;
  m.materials.push_back(mat);
  prim.material = 0;
  tinygltf::Mesh mesh;
  mesh.name = "stick figure";
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  std::vector<float> ibm;
  for (size_t i = 0; i < J; ++i) {
    const glm::dmat4 inv = glm::inverse(rest[i]);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm.push_back(float(inv[c][r]));  // column-major, as glTF stores them
  }
  tinygltf::Skin skin;
  skin.name = "skeleton";
  for (size_t i = 0; i < J; ++i) skin.joints.push_back(static_cast<int>(i));
  skin.skeleton = 0;
  skin.inverseBindMatrices = bw.floats(ibm, TINYGLTF_TYPE_MAT4, 16);
  m.skins.push_back(skin);
  tinygltf::Node node;
  node.name = "dancer";
  node.mesh = 0;
  node.skin = 0;
  m.nodes.push_back(node);
  m.scenes[0].nodes.push_back(static_cast<int>(m.nodes.size() - 1));
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

// .gltf: tinygltf writes the JSON and its .bin into a hidden partial folder beside the target;
// both are then renamed into place, the .bin first, so the .gltf never names a missing buffer.
void write_gltf_with_bin(tinygltf::Model& model, const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const std::string bin = target.stem().string() + ".bin";
  model.buffers[0].uri = bin;
  const fs::path dir = begin_partial(path) + ".d";
  std::error_code ec;
  fs::create_directory(dir, ec);
  if (ec) throw output_error(path + ": cannot create a temporary folder (" + ec.message() + ")");
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{dir};
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, (dir / target.filename()).string(), false, false, true, false))
    throw output_error(path + ": cannot write the glTF (disk full?)");
  fs::rename(dir / bin, target.parent_path() / bin, ec);
  if (!ec) fs::rename(dir / target.filename(), target, ec);
  if (ec) throw output_error(path + ": cannot rename into place (" + ec.message() + ")");
}

// .glb (one file) or .gltf with its .bin beside it, atomically.
void save(tinygltf::Model& model, const std::string& path) {
  if (lower_extension(path) == ".gltf") return write_gltf_with_bin(model, path);
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true)) throw output_error(path + ": cannot serialise the glTF");
  write_file_atomic(path, out.str());
}

void check_dance(const std::string& path, const BvhClip& dance) {
  const std::string ext = lower_extension(path);
  if (ext != ".glb" && ext != ".gltf") throw usage_error(path + ": a glTF output is named .glb or .gltf");
  if (dance.joints.empty() || dance.frames < 1) throw output_error(path + ": the dance has no joints or no frames");
}

}  // namespace

void write_gltf_on_model(const std::string& path, const BvhClip& dance, const std::string& model_path,
                         const std::string& model_name) {
  check_dance(path, dance);
  const std::string name = model_name.empty() ? model_path : model_name;
  const GltfRig rig = read_gltf_rig(model_path);
  bool same = rig.skeleton.joints.size() == dance.joints.size();
  for (size_t j = 0; same && j < dance.joints.size(); ++j) same = rig.skeleton.joints[j].name == dance.joints[j].name;
  if (!same)
    throw input_error(name + ": the model's first skin (" + std::to_string(rig.skeleton.joints.size()) +
                      " joints) is not the skeleton the dance is on (" + std::to_string(dance.joints.size()) +
                      " joints); a model whose meshes are skinned to different bones needs them in one skin");
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const bool ok = lower_extension(model_path) == ".glb" ? loader.LoadBinaryFromFile(&model, &err, &warn, model_path)
                                                        : loader.LoadASCIIFromFile(&model, &err, &warn, model_path);
  if (!ok) throw input_error(model_path + ": not a readable glTF file (" + err + ")");
  if (model.buffers.size() > 1)
    throw input_error(model_path + ": a model with " + std::to_string(model.buffers.size()) +
                      " buffers is not supported; re-export it as one .glb");
  if (!model.buffers.empty()) model.buffers[0].uri.clear();  // written as the output's own buffer
  model.animations.clear();
  // Inverse bind matrices must be affine to the bit (glTF 2.0, 3.7.3.1); Assimp's FBX importer
  // leaves float rounding in their last row, which is set to (0, 0, 0, 1).
  for (const tinygltf::Skin& skin : model.skins) {
    if (skin.inverseBindMatrices < 0) continue;
    tinygltf::Accessor& a = model.accessors[skin.inverseBindMatrices];
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || a.type != TINYGLTF_TYPE_MAT4 || a.bufferView < 0) continue;
    const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
    const size_t stride = v.byteStride ? v.byteStride : 64;
    std::vector<unsigned char>& data = model.buffers[v.buffer].data;
    for (size_t i = 0; i < a.count; ++i) {
      const size_t at = v.byteOffset + a.byteOffset + i * stride;
      if (at + 64 > data.size()) break;
      for (int k : {3, 7, 11, 15}) {
        const float value = k == 15 ? 1.0f : 0.0f;
        std::memcpy(&data[at + 4 * k], &value, 4);
      }
    }
    for (std::vector<double>* bound : {&a.minValues, &a.maxValues})
      if (bound->size() == 16)
        for (int k : {3, 7, 11, 15}) (*bound)[k] = k == 15 ? 1.0 : 0.0;
  }
  // An animated node may not carry a matrix (glTF 2.0, 3.7.2.1): a joint given as one (Assimp's
  // exporter writes them so) is written as its translation, rotation and scale.
  for (size_t j = 0; j < dance.joints.size(); ++j) {
    tinygltf::Node& node = model.nodes[rig.node_of_joint[j]];
    if (node.matrix.size() != 16) continue;
    glm::dmat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = node.matrix[c * 4 + r];
    glm::dvec3 scale, t, skew;
    glm::dvec4 persp;
    glm::dquat q;
    glm::decompose(m, scale, q, t, skew, persp);
    node.matrix.clear();
    node.translation = {t.x, t.y, t.z};
    node.rotation = {q.x, q.y, q.z, q.w};
    node.scale = {scale.x, scale.y, scale.z};
  }
  BufferWriter bw(model);
  const int64_t n = dance.frames;
  const size_t J = dance.joints.size();
  DanceAnimation anim(bw, dance);
  // Posed world matrix of each joint's node: the dance's world rotation (relative to the baked-out
  // rest) applied to the node's rest orientation and scale, at the dance's joint position; a node
  // that is no joint keeps its rest. Its local transform is then its parent's inverse times it.
  std::vector<int> joint_of_node(model.nodes.size(), -1);
  for (size_t j = 0; j < J; ++j) joint_of_node[rig.node_of_joint[j]] = static_cast<int>(j);
  std::vector<std::vector<float>> rot(J), trans(J);
  std::vector<glm::dmat4> fk, posed(model.nodes.size());
  for (int64_t k = 0; k < n; ++k) {
    forward_kinematics(dance, k, fk);
    for (size_t j = 0; j < J; ++j) {
      const int node = rig.node_of_joint[j];
      glm::dmat4 p(glm::dmat3(fk[j]) * glm::dmat3(rig.node_rest_world[node]));
      p[3] = fk[j][3];
      posed[node] = p;
    }
    for (size_t j = 0; j < J; ++j) {
      const int node = rig.node_of_joint[j], parent = rig.parent_node[node];
      const glm::dmat4 parent_world = parent < 0 ? glm::dmat4(1.0) : joint_of_node[parent] >= 0 ? posed[parent] : rig.node_rest_world[parent];
      const glm::dmat4 local = glm::inverse(parent_world) * posed[node];
      glm::dvec3 scale, t, skew;
      glm::dvec4 persp;
      glm::dquat q;
      glm::decompose(local, scale, q, t, skew, persp);
      DanceAnimation::push_rotation(rot[j], q);
      if (dance.joints[j].parent < 0) trans[j].insert(trans[j].end(), {float(t.x), float(t.y), float(t.z)});
    }
  }
  for (size_t j = 0; j < J; ++j) {
    anim.channel(rig.node_of_joint[j], "rotation", bw.floats(rot[j], TINYGLTF_TYPE_VEC4, 4));
    if (!trans[j].empty()) anim.channel(rig.node_of_joint[j], "translation", bw.floats(trans[j], TINYGLTF_TYPE_VEC3, 3));
  }
  model.animations.push_back(anim.take());
  model.asset.generator = "dancegraph (on " + std::filesystem::path(name).filename().string() + ")";
  save(model, path);
}

void write_gltf(const std::string& path, const BvhClip& dance, double metres_per_unit) {
  check_dance(path, dance);
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "dancegraph";
  BufferWriter bw(model);
  add_skeleton_nodes(model, dance, metres_per_unit);
  model.scenes.resize(1);
  model.defaultScene = 0;
  for (size_t i = 0; i < dance.joints.size(); ++i)
    if (dance.joints[i].parent < 0) model.scenes[0].nodes.push_back(static_cast<int>(i));
  add_animation(model, bw, dance, metres_per_unit);
  add_stick_figure(model, bw, dance, metres_per_unit);
  save(model, path);
}

}  // namespace dg
