// A skinned glTF 2.0 model (.glb or .gltf) read as a skeleton to put dances on: its first skin's
// joints as a BVH hierarchy whose rest rotations are baked out (every joint's offset is its rest
// position relative to its parent's, in world axes and metres), with the glTF node of each joint
// and its rest world matrix, so that a dance on that hierarchy can be put back on the model's own
// nodes, rest rotations and scales included.
#pragma once
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "host/io/bvh.h"

namespace dg {

struct GltfRig {
  BvhClip skeleton;                   // no motion; root: 6 channels, others 3 (Z, X, Y rotations)
  std::vector<int> node_of_joint;     // the glTF node of each skeleton joint
  std::vector<int> parent_node;       // the glTF parent node of each glTF node (-1: a scene root)
  std::vector<glm::dmat4> node_rest_world;  // every node's rest world matrix
};

// Throws dg::Error(Input) naming the file: unreadable, no skin, a skin with several roots.
GltfRig read_gltf_rig(const std::string& path);
bool is_gltf_path(const std::string& path);  // .glb or .gltf

}  // namespace dg
