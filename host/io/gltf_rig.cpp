#include "host/io/gltf_rig.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <filesystem>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/gtx/quaternion.hpp>

#include "host/util/error.h"

namespace dg {
namespace {

glm::dmat4 node_local(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 m(1.0);
  if (n.translation.size() == 3) m = glm::translate(m, glm::dvec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) m *= glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3) m = glm::scale(m, glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return m;
}

}  // namespace

bool is_gltf_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".glb" || ext == ".gltf";
}

GltfRig read_gltf_rig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw input_error(path + ": no such file");
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  // The skeleton needs no pixels: images are not decoded.
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                           void*) { return true; },
                        nullptr);
  std::string err, warn;
  const bool ok = std::filesystem::path(path).extension() == ".glb" ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                                                                     : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) throw input_error(path + ": not a readable glTF file (" + err + ")");
  if (model.skins.empty()) throw input_error(path + ": the model has no skin, so no skeleton to put the dance on");
  const tinygltf::Skin& skin = model.skins[0];
  const size_t N = model.nodes.size();
  GltfRig rig;
  rig.parent_node.assign(N, -1);
  for (size_t i = 0; i < N; ++i)
    for (int c : model.nodes[i].children) {
      if (c < 0 || static_cast<size_t>(c) >= N || rig.parent_node[c] >= 0) throw input_error(path + ": a node hierarchy that is not a tree");
      rig.parent_node[c] = static_cast<int>(i);
    }
  // Rest world matrices, parents first: a depth-first walk from the roots, children in their
  // order, which is the order a BVH file lists its joints in (so the channels line up).
  rig.node_rest_world.assign(N, glm::dmat4(1.0));
  std::vector<int> order, stack;
  for (size_t i = N; i-- > 0;)
    if (rig.parent_node[i] < 0) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    const glm::dmat4 local = node_local(model.nodes[i]);
    rig.node_rest_world[i] = rig.parent_node[i] < 0 ? local : rig.node_rest_world[rig.parent_node[i]] * local;
    const auto& children = model.nodes[i].children;
    for (auto c = children.rbegin(); c != children.rend(); ++c) stack.push_back(*c);
  }
  std::vector<int> joint_of_node(N, -1);
  for (int n : skin.joints) {
    if (n < 0 || static_cast<size_t>(n) >= N) throw input_error(path + ": the skin names a node that does not exist");
    joint_of_node[n] = 0;
  }
  // Joints in walk order (parents before children); the skeleton's parent is the nearest joint above.
  BvhClip& sk = rig.skeleton;
  sk.path = path;
  int roots = 0;
  for (int n : order) {
    if (joint_of_node[n] < 0) continue;
    int p = rig.parent_node[n];
    while (p >= 0 && joint_of_node[p] < 0) p = rig.parent_node[p];
    const glm::dvec3 at(rig.node_rest_world[n][3]);
    roots += p < 0;
    joint_of_node[n] = add_baked_joint(sk, model.nodes[n].name.empty() ? "node" + std::to_string(n) : model.nodes[n].name,
                                       p >= 0 ? joint_of_node[p] : -1, p >= 0 ? at - glm::dvec3(rig.node_rest_world[p][3]) : at);
    rig.node_of_joint.push_back(n);
  }
  if (roots != 1) throw input_error(path + ": the skin's joints form " + std::to_string(roots) + " separate skeletons; one is needed");
  sk.frame_time = 1.0 / 30;
  return rig;
}

}  // namespace dg
