// A rigged model file that Assimp reads (FBX, COLLADA .dae, and the other formats it imports)
// read as a skeleton to put dances on: the bones its meshes are skinned to, as a BVH hierarchy
// with the rest rotations baked out (each joint's offset is its rest position relative to its
// parent's, in world axes and the file's units), named as the bones. The mesh itself is not kept:
// a glTF output on such a rig carries the stick figure (a glTF rig keeps its mesh: gltf_rig.h).
#pragma once
#include <string>

#include "host/io/bvh.h"

namespace dg {

// Throws dg::Error(Input) naming the file: unreadable, or no skinned bones, or several skeletons.
BvhClip read_model_skeleton(const std::string& path);

}  // namespace dg
