#include "host/io/model_rig.h"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <filesystem>
#include <functional>
#include <set>
#include <vector>

#include "host/io/gltf_rig.h"
#include "host/util/error.h"

namespace dg {

bool is_assimp_model_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext != ".bvh" && !is_gltf_path(path);
}

BvhClip read_model_skeleton(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw input_error(path + ": no such file");
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  if (!scene || !scene->mRootNode)
    throw input_error(path + ": not a model Assimp can read (" + std::string(importer.GetErrorString()) + ")");
  std::set<std::string> bones;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m)
    for (unsigned b = 0; b < scene->mMeshes[m]->mNumBones; ++b) bones.insert(scene->mMeshes[m]->mBones[b]->mName.C_Str());
  if (bones.empty()) throw input_error(path + ": the model has no skinned bones, so no skeleton to put the dance on");
  BvhClip sk;
  sk.path = path;
  sk.frame_time = 1.0 / 30;
  int roots = 0;
  std::vector<glm::dvec3> joint_world;  // each joint's rest position
  // Depth first from the root, parents before children; a node's world transform is its parents'
  // times its own (Assimp's matrices are row-major with the translation in the last column).
  std::function<void(const aiNode*, const glm::dmat4&, int)> walk = [&](const aiNode* node, const glm::dmat4& parent_world,
                                                                        int parent_joint) {
    const aiMatrix4x4& t = node->mTransformation;
    glm::dmat4 local;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) local[c][r] = t[r][c];
    const glm::dmat4 world = parent_world * local;
    int joint = parent_joint;
    if (bones.count(node->mName.C_Str())) {
      const glm::dvec3 at(world[3]);
      roots += parent_joint < 0;
      joint = add_baked_joint(sk, node->mName.C_Str(), parent_joint, parent_joint >= 0 ? at - joint_world[parent_joint] : at);
      joint_world.push_back(at);
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) walk(node->mChildren[c], world, joint);
  };
  walk(scene->mRootNode, glm::dmat4(1.0), -1);
  if (roots != 1) throw input_error(path + ": the model's bones form " + std::to_string(roots) + " separate skeletons; one is needed");
  return sk;
}

void export_model_as_glb(const std::string& model_path, const std::string& glb_path) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(model_path, 0);
  if (!scene || !scene->mRootNode)
    throw input_error(model_path + ": not a model Assimp can read (" + std::string(importer.GetErrorString()) + ")");
  Assimp::Exporter exporter;
  if (exporter.Export(scene, "glb2", glb_path) != aiReturn_SUCCESS)
    throw input_error(model_path + ": Assimp cannot convert the model to glTF (" + std::string(exporter.GetErrorString()) + ")");
}

}  // namespace dg
