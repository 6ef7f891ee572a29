// A rigged model file that Assimp reads (FBX, COLLADA .dae, and the other formats it imports)
// read as a skeleton to put dances on: the bones its meshes are skinned to, as a BVH hierarchy
// with the rest rotations baked out (each joint's offset is its rest position relative to its
// parent's, in world axes and the file's units), named as the bones. A glTF output on such a rig
// carries the model's mesh and skin through export_model_as_glb (Assimp's glTF 2.0 exporter) and
// the glTF rig's path (gltf_rig.h).
#pragma once
#include <string>

#include "host/io/bvh.h"

namespace dg {

// Whether a rig file is read through Assimp: neither BVH nor glTF (by extension, in any case).
bool is_assimp_model_path(const std::string& path);

// Throws dg::Error(Input) naming the file: unreadable, or no skinned bones, or several skeletons.
BvhClip read_model_skeleton(const std::string& path);

// The whole model (meshes, skins, materials, rest pose) written as binary glTF 2.0 by Assimp's own
// exporter. Throws dg::Error(Input) naming the model when Assimp cannot read or convert it.
void export_model_as_glb(const std::string& model_path, const std::string& glb_path);

}  // namespace dg
