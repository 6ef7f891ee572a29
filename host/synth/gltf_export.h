// The dance as glTF 2.0 (written by tinygltf): the skeleton as a node hierarchy in metres, one
// animation with a rotation channel per rotating joint and the root's translation, sampled at the
// dance's frame rate over its whole duration; and a stick figure (a thin box along each bone,
// skinned rigidly to it) so that any glTF viewer shows the dancer. `.glb` is one binary file;
// `.gltf` is JSON with its buffer in a `.bin` beside it. Both are written atomically.
#pragma once
#include <string>

#include "host/io/bvh.h"

namespace dg {

// `dance`: the dance on a BVH skeleton (retarget_to_bvh), in file units; `metres_per_unit` scales
// them. Throws dg::Error(Output) naming the file; dg::Error(Usage) for another extension.
void write_gltf(const std::string& path, const BvhClip& dance, double metres_per_unit);

// The dance put on a skinned glTF model's own nodes: `dance` is on that model's skeleton as
// read_gltf_rig gives it (in metres), and the output is the model (its meshes, skin, inverse bind
// matrices, materials) with its animations replaced by the dance, each joint's rotation (its rest
// rotation included) and the root's translation per frame. `model_name` names the model in errors
// and in the asset's generator where `model_path` is a conversion of it (default: model_path).
// Throws dg::Error(Input) naming the model when its first skin is not the dance's skeleton.
void write_gltf_on_model(const std::string& path, const BvhClip& dance, const std::string& model_path,
                         const std::string& model_name = "");

}  // namespace dg
