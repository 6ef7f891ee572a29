// The dance on a rig of the user's own (--skeleton): a skeleton made here with joint names the
// name mapper does not know (so a mapping file names them), another size and unit (1.25 times the
// demo skeleton, in centimetres) and another rest pose (arms hanging 45 degrees, not a T-pose).
// Its body-model joints follow the dance scaled to the rig, its ankles land on the planted feet,
// and a rig that lacks joints is refused by name.
#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/matrix_decompose.hpp>
#include <glm/gtx/quaternion.hpp>
#include <glm/gtx/rotate_vector.hpp>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/io/gltf_rig.h"
#include "host/motion/figures.h"
#include "host/music/analysis.h"
#include "host/synth/bvh_export.h"
#include "host/synth/footplant.h"
#include "host/synth/gltf_export.h"
#include "host/synth/pose_sequence.h"
#include "host/util/error.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

constexpr double kRigScale = 1.25;

// The demo skeleton renamed J00, J01..., scaled, in centimetres, with A-pose arms; and the mapping
// file that names its joints for the body model.
std::string write_rig(const std::string& dir, const MotionClip& demo) {
  BvhClip rig = demo.skeleton;
  nlohmann::json mapping;
  std::vector<bool> left_arm(rig.joints.size(), false), right_arm(rig.joints.size(), false);
  for (size_t i = 0; i < rig.joints.size(); ++i) {
    BvhJoint& j = rig.joints[i];
    for (int k = 0; k < kModelJoints; ++k)
      if (demo.mapping.joint[k] == static_cast<int>(i)) mapping[kModelJointNames[k]] = "J" + std::to_string(100 + i);
    const int p = j.parent;
    left_arm[i] = p >= 0 && (p == demo.mapping.joint[kLShoulder] || left_arm[p]);
    right_arm[i] = p >= 0 && (p == demo.mapping.joint[kRShoulder] || right_arm[p]);
    auto pose = [&](glm::dvec3 v) {
      if (left_arm[i]) v = glm::rotateZ(v, glm::radians(-45.0));
      if (right_arm[i]) v = glm::rotateZ(v, glm::radians(45.0));
      return v * (100.0 * kRigScale * demo.mapping.scale);
    };
    j.offset = pose(j.offset);
    j.end_offset = pose(j.end_offset);
  }
  for (size_t i = 0; i < rig.joints.size(); ++i) rig.joints[i].name = "J" + std::to_string(100 + i);
  rig.frame_time = 1.0 / 30;
  rig.frames = 1;
  rig.motion.assign(rig.channels, 0.0);
  write_bvh(dir + "/rig.bvh", rig);
  std::ofstream(dir + "/rig.json") << mapping.dump(1);
  return dir + "/rig.bvh";
}

// The demo's dance, its feet cleaned up, as the pipeline makes it.
struct DemoDance {
  MotionGraph graph;
  Choreography choreo;
  std::vector<OutputFrame> frames;
};
DemoDance demo_dance(const std::string& dir) {
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  DemoDance d;
  d.graph = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  auto song = assets::make_demo_song();
  write_wav(dir + "/song.wav", song.samples, song.sample_rate, song.channels);
  d.choreo = synthesize(d.graph, analyze_music_file(dir + "/song.wav", MusicParams{}, *cpu), SynthParams{}, *cpu);
  FrameStore frames = pose_sequence(d.graph, d.choreo);
  clean_footplants(frames, contacts_along(d.graph, d.choreo), d.choreo.fps, FootplantParams{});
  d.frames = frames.to_vector();
  return d;
}

// The command line's inputs: the demo library's clips as BVH files in DIR/clips and the demo song
// as DIR/song.wav. Returns the first clip, analysed.
MotionClip write_demo_inputs(const std::string& dir) {
  std::filesystem::create_directories(dir + "/clips");
  MotionClip first;
  for (auto& c : assets::make_demo_motion_library()) {
    write_bvh(dir + "/clips/" + c.name + ".bvh", c.bvh);
    if (first.name.empty()) first = make_motion_clip(c.bvh, c.name, 0, MotionParams{});
  }
  auto song = assets::make_demo_song();
  write_wav(dir + "/song.wav", song.samples, song.sample_rate, song.channels);
  return first;
}

TEST(Rig, TheDanceOnARigOfItsOwnFollowsTheScaledPoseAndKeepsItsFeet) {
  const std::string dir = test::temp_dir("rig");
  const DemoDance d = demo_dance(dir);
  const MotionGraph& g = d.graph;
  const Choreography& ch = d.choreo;
  const std::vector<OutputFrame>& frames = d.frames;

  const std::string path = write_rig(dir, g.library.clips[0]);
  EXPECT_THROW(load_rig(path, MotionParams{}), Error) << "its joint names are its own";
  MotionParams rp;
  rp.mapping = read_mapping_file(dir + "/rig.json");
  const MotionClip rig = load_rig(path, rp);
  EXPECT_EQ(rig.mapping.units, "cm");
  const double s = rig.body_height / rest_body_height(g.library.clips[0].skeleton, g.library.clips[0].mapping);
  EXPECT_NEAR(s, kRigScale, 1e-9);
  std::vector<OutputFrame> scaled = frames;
  for (auto& f : scaled)
    for (auto& p : f.joints) p *= s;
  const BvhClip out = retarget_to_bvh(rig, scaled, ch.fps);
  ASSERT_EQ(out.joints.size(), rig.skeleton.joints.size());
  EXPECT_EQ(out.joints[0].name, "J100");
  const BvhClip back = parse_bvh(format_bvh(out), "rig-dance.bvh");
  // The same dance on the library's own skeleton: the rig's ankles must move exactly as its ankles
  // do, scaled, so that what the cleanup planted stays planted on the rig.
  const BvhClip own = retarget_to_bvh(g.library.clips[0], frames, ch.fps);
  const SkeletonMapping& om = g.library.clips[0].mapping;
  std::vector<glm::dmat4> w, wo;
  double worst = 0, worst_ankle = 0;
  for (int64_t f = 0; f < back.frames; f += 3) {
    forward_kinematics(back, f, w);
    forward_kinematics(own, f, wo);
    for (int k = 0; k < kModelJoints; ++k) {
      const glm::dvec3 p = to_world(rig.mapping, glm::dvec3(w[rig.mapping.joint[k]][3]));
      worst = std::max(worst, glm::length(p - scaled[f].joints[k]));
      if (k == kLAnkle || k == kRAnkle)
        worst_ankle = std::max(worst_ankle, glm::length(p - s * to_world(om, glm::dvec3(wo[om.joint[k]][3]))));
    }
  }
  EXPECT_LT(worst, 0.03 * s) << "metres";
  EXPECT_LT(worst_ankle, 0.001 * s) << "metres";
}

// The command line: --skeleton with its mapping puts both outputs on the rig, with the rig's joint
// names and offsets; without --bvh or --gltf, or without the mapping its names need, it says why.
// A rig whose root has an OFFSET (as a CC take's, 105 cm): three.js's BVHLoader, which adds the
// OFFSET to the root's position channels, puts the dance's root where read_bvh does, in the BVH
// written alone (streamed) and beside a glTF; before, it floated the figure by that OFFSET.
TEST(Rig, ThreeJsReadsTheDanceBvhWithItsRootWhereWeDo) {
  REQUIRE_WEB_CLIENTS();
  const std::string dir = test::temp_dir("rig-three-bvh");
  const MotionClip first = write_demo_inputs(dir);
  BvhClip rig = first.skeleton;
  ASSERT_EQ(rig.joints[0].parent, -1);
  rig.joints[0].offset = glm::dvec3(0.1, 1.05, -0.2) / first.mapping.scale;
  rig.frames = 1;
  rig.motion.assign(rig.channels, 0.0);
  write_bvh(dir + "/rig.bvh", rig);
  const std::string base = "dance --music " + dir + "/song.wav --motion " + dir + "/clips --quiet --skeleton " + dir + "/rig.bvh";
  std::string out;
  ASSERT_EQ(test::run_cli(base + " --bvh " + dir + "/alone.bvh", &out), 0) << out;
  ASSERT_EQ(test::run_cli(base + " --bvh " + dir + "/beside.bvh --gltf " + dir + "/beside.glb", &out), 0) << out;
  for (const char* name : {"/alone.bvh", "/beside.bvh"}) {
    const BvhClip d = read_bvh(dir + name);
    EXPECT_EQ(d.joints[0].offset, glm::dvec3(0.0)) << name;
    const nlohmann::json three = test::run_node("read_bvh.mjs " + dir + name);
    ASSERT_EQ(three.value("frames", 0), d.frames) << name << ": " << three.dump().substr(0, 300);
    const std::vector<double> p = three["positions"].get<std::vector<double>>();
    std::vector<glm::dmat4> world;
    double worst = 0;
    for (int64_t f = 0; f < d.frames; ++f) {
      forward_kinematics(d, f, world);
      worst = std::max(worst, glm::length(glm::dvec3(world[0][3]) - glm::dvec3(p[3 * f], p[3 * f + 1], p[3 * f + 2])));
    }
    EXPECT_LT(worst * first.mapping.scale, 1e-5) << name << ": three.js's root is " << worst << " file units from ours";
  }
}

TEST(Rig, DanceWritesTheBvhAndGltfOnTheRig) {
  const std::string dir = test::temp_dir("rig-cli");
  const MotionClip first = write_demo_inputs(dir);
  const std::string rig = write_rig(dir, first);
  const std::string base = "dance --music " + dir + "/song.wav --motion " + dir + "/clips --quiet --skeleton " + rig;
  std::string out;
  ASSERT_EQ(test::run_cli(base + " --skeleton-mapping " + dir + "/rig.json --bvh " + dir + "/d.bvh --gltf " + dir + "/d.glb", &out), 0) << out;
  const BvhClip d = read_bvh(dir + "/d.bvh");
  const BvhClip r = read_bvh(rig);
  ASSERT_EQ(d.joints.size(), r.joints.size());
  for (size_t i = 0; i < d.joints.size(); ++i) {
    EXPECT_EQ(d.joints[i].name, r.joints[i].name);
    // The root's OFFSET is zero: its position channels place it (ThreeJsReadsTheDanceBvh...).
    const glm::dvec3 offset = r.joints[i].parent < 0 ? glm::dvec3(0.0) : r.joints[i].offset;
    EXPECT_LT(glm::length(d.joints[i].offset - offset), 1e-4) << d.joints[i].name;
  }
  EXPECT_GT(std::filesystem::file_size(dir + "/d.glb"), 1000u);
  EXPECT_EQ(test::run_cli(base, &out), 2) << out;
  EXPECT_NE(out.find("--skeleton needs --bvh or --gltf"), std::string::npos) << out;
  EXPECT_EQ(test::run_cli(base + " --bvh " + dir + "/e.bvh", &out), 1) << out;
  EXPECT_NE(out.find("rig.bvh"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/e.bvh"));
}

// A skinned glTF rig made here in the manner of a Mixamo export: the demo skeleton with our own
// stick figure skinned to it, its joints named "mixamorig:...", under an "Armature" node that
// scales centimetres to metres, and every joint node turned by a rest rotation of its own (30
// degrees about an axis that varies), with its children's translations and the inverse bind
// matrices recomputed so that the rest shape is the same.
std::string write_gltf_rig(const std::string& dir, const MotionClip& demo, const std::string& prefix = "mixamorig:") {
  BvhClip rest = demo.skeleton;
  rest.frames = 1;
  rest.frame_time = 1.0 / 30;
  rest.motion.assign(rest.channels, 0.0);
  write_gltf(dir + "/base.glb", rest, demo.mapping.scale);
  tinygltf::Model m;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  EXPECT_TRUE(io.LoadBinaryFromFile(&m, &err, &warn, dir + "/base.glb")) << err;
  m.animations.clear();
  const auto& joints = m.skins[0].joints;
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i)
    for (int c : m.nodes[i].children) parent[c] = static_cast<int>(i);
  // Old world positions (the base has no rotations), new world matrices with the rest rotations.
  std::vector<glm::dvec3> pos(m.nodes.size(), glm::dvec3(0.0));
  for (size_t i = 0; i < m.nodes.size(); ++i) {  // parents come first in our export
    const auto& t = m.nodes[i].translation;
    pos[i] = (parent[i] >= 0 ? pos[parent[i]] : glm::dvec3(0.0)) + (t.size() == 3 ? glm::dvec3(t[0], t[1], t[2]) : glm::dvec3(0.0));
  }
  const double cm = 0.01;
  std::vector<glm::dmat4> world(m.nodes.size(), glm::dmat4(1.0));
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const glm::dvec3 axis = glm::normalize(glm::dvec3(std::sin(1.7 * i), std::cos(0.9 * i), 0.5));
    glm::dmat4 w = glm::translate(glm::dmat4(1.0), pos[i]) * glm::mat4_cast(glm::angleAxis(glm::radians(30.0), axis));
    world[i] = glm::scale(w, glm::dvec3(cm));  // what the Armature's scale makes of each node below it
  }
  const glm::dmat4 armature = glm::scale(glm::dmat4(1.0), glm::dvec3(cm));
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    if (m.nodes[i].mesh >= 0) continue;
    const glm::dmat4 pw = parent[i] >= 0 ? world[parent[i]] : armature;
    const glm::dmat4 local = glm::inverse(pw) * world[i];
    glm::dvec3 sc, t, skew;
    glm::dvec4 persp;
    glm::dquat q;
    glm::decompose(local, sc, q, t, skew, persp);
    m.nodes[i].translation = {t.x, t.y, t.z};
    m.nodes[i].rotation = {q.x, q.y, q.z, q.w};
    if (std::abs(sc.x - 1) > 1e-9) m.nodes[i].scale = {sc.x, sc.y, sc.z};
    m.nodes[i].name = prefix + m.nodes[i].name;
  }
  // The inverse bind matrices of the new rest pose.
  const tinygltf::Accessor& acc = m.accessors[m.skins[0].inverseBindMatrices];
  const tinygltf::BufferView& view = m.bufferViews[acc.bufferView];
  float* ibm = reinterpret_cast<float*>(m.buffers[0].data.data() + view.byteOffset + acc.byteOffset);
  for (size_t j = 0; j < joints.size(); ++j) {
    const glm::dmat4 inv = glm::inverse(world[joints[j]]);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm[j * 16 + c * 4 + r] = float(inv[c][r]);
  }
  tinygltf::Node arm;
  arm.name = "Armature";
  arm.scale = {cm, cm, cm};
  for (int r : m.scenes[0].nodes)
    if (m.nodes[r].mesh < 0) arm.children.push_back(r);
  m.nodes.push_back(arm);
  std::vector<int> roots{static_cast<int>(m.nodes.size() - 1)};
  for (int r : m.scenes[0].nodes)
    if (m.nodes[r].mesh >= 0) roots.push_back(r);
  m.scenes[0].nodes = roots;
  const std::string path = dir + "/rig.glb";
  EXPECT_TRUE(io.WriteGltfSceneToFile(&m, path, true, true, false, true));
  return path;
}

// World positions of every node of a glTF at keyframe k of its first animation (node TRS, the
// animated ones replaced, composed down the hierarchy in any node order).
std::vector<glm::dvec3> gltf_world_positions(const tinygltf::Model& m, size_t k) {
  const size_t N = m.nodes.size();
  std::vector<glm::dvec3> t(N, glm::dvec3(0.0)), sc(N, glm::dvec3(1.0));
  std::vector<glm::dquat> r(N, glm::dquat(1, 0, 0, 0));
  std::vector<int> has_matrix(N, 0);
  std::vector<glm::dmat4> matrix(N, glm::dmat4(1.0));
  for (size_t i = 0; i < N; ++i) {
    const auto& n = m.nodes[i];
    if (n.matrix.size() == 16) {  // a node given as a matrix (never an animated one)
      has_matrix[i] = 1;
      for (int c = 0; c < 4; ++c)
        for (int row = 0; row < 4; ++row) matrix[i][c][row] = n.matrix[c * 4 + row];
    }
    if (n.translation.size() == 3) t[i] = {n.translation[0], n.translation[1], n.translation[2]};
    if (n.rotation.size() == 4) r[i] = glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
    if (n.scale.size() == 3) sc[i] = {n.scale[0], n.scale[1], n.scale[2]};
  }
  auto value = [&](int accessor, int width) {
    const auto& a = m.accessors[accessor];
    const auto& v = m.bufferViews[a.bufferView];
    const float* p = reinterpret_cast<const float*>(m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset) + k * width;
    return std::vector<double>(p, p + width);
  };
  for (const auto& ch : m.animations.at(0).channels) {
    const int out = m.animations[0].samplers[ch.sampler].output;
    if (ch.target_path == "translation") {
      auto v = value(out, 3);
      t[ch.target_node] = {v[0], v[1], v[2]};
    } else if (ch.target_path == "rotation") {
      auto v = value(out, 4);
      r[ch.target_node] = glm::dquat(v[3], v[0], v[1], v[2]);
    }
  }
  std::vector<int> parent(N, -1);
  for (size_t i = 0; i < N; ++i)
    for (int c : m.nodes[i].children) parent[c] = static_cast<int>(i);
  std::vector<glm::dvec3> pos(N);
  for (size_t i = 0; i < N; ++i) {
    glm::dmat4 w(1.0);
    for (int n = static_cast<int>(i); n >= 0; n = parent[n])
      w = (has_matrix[n] ? matrix[n] : glm::scale(glm::translate(glm::dmat4(1.0), t[n]) * glm::mat4_cast(r[n]), sc[n])) * w;
    pos[i] = glm::dvec3(w[3]);
  }
  return pos;
}

TEST(Rig, AGltfRigKeepsItsMeshSkinAndRestPoseAndDancesTheScaledPose) {
  const std::string dir = test::temp_dir("rig-gltf");
  const DemoDance d = demo_dance(dir);
  const MotionGraph& g = d.graph;
  const Choreography& ch = d.choreo;
  const std::vector<OutputFrame>& frames = d.frames;

  const std::string path = write_gltf_rig(dir, g.library.clips[0]);
  const MotionClip rig = load_rig(path, MotionParams{});
  EXPECT_EQ(rig.mapping.units, "m");
  const double s = rig.body_height / rest_body_height(g.library.clips[0].skeleton, g.library.clips[0].mapping);
  EXPECT_NEAR(s, 1.0, 1e-6) << "the same skeleton, rotated and rescaled at rest";
  std::vector<OutputFrame> scaled = frames;
  for (auto& f : scaled)
    for (auto& p : f.joints) p *= s;
  const BvhClip dance = retarget_to_bvh(rig, scaled, ch.fps);
  write_gltf_on_model(dir + "/on_rig.glb", dance, path);
  // Its BVH (the rest rotations baked out) lists the joints depth first, as the file is read back:
  // the reloaded file moves as the dance does.
  const BvhClip reloaded = parse_bvh(format_bvh(dance), "on_rig.bvh");
  std::vector<glm::dmat4> wa, wb;
  double bvh_worst = 0;
  for (int64_t f = 0; f < dance.frames; f += 50) {
    forward_kinematics(dance, f, wa);
    forward_kinematics(reloaded, f, wb);
    for (size_t j = 0; j < wa.size(); ++j) bvh_worst = std::max(bvh_worst, glm::length(glm::dvec3(wa[j][3]) - glm::dvec3(wb[j][3])));
  }
  EXPECT_LT(bvh_worst, 1e-4);

  tinygltf::Model in, out;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  ASSERT_TRUE(io.LoadBinaryFromFile(&in, &err, &warn, path)) << err;
  ASSERT_TRUE(io.LoadBinaryFromFile(&out, &err, &warn, dir + "/on_rig.glb")) << err;
  ASSERT_EQ(out.meshes.size(), 1u);
  ASSERT_EQ(out.skins.size(), 1u);
  EXPECT_EQ(out.skins[0].joints, in.skins[0].joints);
  EXPECT_EQ(out.nodes.size(), in.nodes.size());
  auto ibm = [](const tinygltf::Model& m) {
    const auto& a = m.accessors[m.skins[0].inverseBindMatrices];
    const auto& v = m.bufferViews[a.bufferView];
    const float* p = reinterpret_cast<const float*>(m.buffers[0].data.data() + v.byteOffset + a.byteOffset);
    return std::vector<float>(p, p + a.count * 16);
  };
  EXPECT_EQ(ibm(out), ibm(in)) << "the inverse bind matrices are the rig's";
  for (size_t i = 0; i < in.nodes.size(); ++i) EXPECT_EQ(out.nodes[i].name, in.nodes[i].name);
  ASSERT_EQ(out.animations.size(), 1u);

  const GltfRig gr = read_gltf_rig(path);
  double worst = 0;
  for (int64_t f = 0; f < dance.frames; f += 5) {
    const auto pos = gltf_world_positions(out, static_cast<size_t>(f));
    for (int k = 0; k < kModelJoints; ++k)
      worst = std::max(worst, glm::length(pos[gr.node_of_joint[rig.mapping.joint[k]]] - scaled[f].joints[k]));
  }
  EXPECT_LT(worst, 0.03 * s) << "metres";
}

// FBX and COLLADA rigs go through Assimp: the Mixamo-like glTF rig above, written by Assimp's own
// exporters, reads back as the same skeleton (names, bones, rest shape, whatever the rest
// rotations and the Armature's scale), and the dance on it follows the scaled pose. (Debian's
// Assimp 5.2.4 writes binary FBX that its own importer refuses, "block offset is out of range":
// the FBX here is its ASCII FBX.)
TEST(Rig, FbxAndColladaRigsReadThroughAssimpAsTheSameSkeleton) {
  const std::string dir = test::temp_dir("rig-assimp");
  const DemoDance d = demo_dance(dir);
  // (COLLADA ids cannot hold a ':', which Assimp's exporter turns into 'w': these names use '_'.)
  const std::string glb = write_gltf_rig(dir, d.graph.library.clips[0], "mixamorig_");
  const MotionClip from_glb = load_rig(glb, MotionParams{});
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(glb, 0);
  ASSERT_TRUE(scene) << importer.GetErrorString();
  Assimp::Exporter exporter;
  for (const auto& [format, ext] : {std::pair<const char*, const char*>{"collada", ".dae"}, {"fbxa", ".fbx"}}) {
    const std::string path = dir + "/rig" + ext;
    ASSERT_EQ(exporter.Export(scene, format, path), aiReturn_SUCCESS) << exporter.GetErrorString();
    const MotionClip rig = load_rig(path, MotionParams{});
    ASSERT_EQ(rig.skeleton.joints.size(), from_glb.skeleton.joints.size()) << ext;
    for (size_t j = 0; j < rig.skeleton.joints.size(); ++j)
      EXPECT_EQ(rig.skeleton.joints[j].name, from_glb.skeleton.joints[j].name) << ext;
    EXPECT_NEAR(rig.body_height, from_glb.body_height, 1e-3 * from_glb.body_height) << ext << ": " << rig.mapping.units;
    const double s = rig.body_height / rest_body_height(d.graph.library.clips[0].skeleton, d.graph.library.clips[0].mapping);
    std::vector<OutputFrame> scaled = d.frames;
    for (auto& f : scaled)
      for (auto& p : f.joints) p *= s;
    const BvhClip out = retarget_to_bvh(rig, scaled, d.choreo.fps);
    std::vector<glm::dmat4> w;
    double worst = 0;
    for (int64_t f = 0; f < out.frames; f += 7) {
      forward_kinematics(out, f, w);
      for (int k = 0; k < kModelJoints; ++k)
        worst = std::max(worst, glm::length(to_world(rig.mapping, glm::dvec3(w[rig.mapping.joint[k]][3])) - scaled[f].joints[k]));
    }
    EXPECT_LT(worst, 0.03 * s) << ext << ": metres";
  }
  std::ofstream(dir + "/empty.dae") << "<?xml version=\"1.0\"?><COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" "
                                       "version=\"1.4.1\"><scene/></COLLADA>";
  try {
    load_rig(dir + "/empty.dae", MotionParams{});
    ADD_FAILURE() << "a model without a skeleton was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("empty.dae"), std::string::npos) << e.what();
  }
}

// `dance --skeleton rig.fbx|rig.dae --gltf`: the output is the model itself (its mesh and skin,
// through Assimp's glTF conversion) dancing, and its joints move as the BVH written on the same
// rig does; the conversion leaves no file behind.
TEST(Rig, FbxAndColladaRigsCarryTheirMeshIntoTheGltf) {
  const std::string dir = test::temp_dir("rig-assimp-mesh");
  const MotionClip first = write_demo_inputs(dir);
  const std::string glb = write_gltf_rig(dir, first, "mixamorig_");
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(glb, 0);
  ASSERT_TRUE(scene) << importer.GetErrorString();
  Assimp::Exporter exporter;
  for (const auto& [format, ext] : {std::pair<const char*, const char*>{"collada", ".dae"}, {"fbxa", ".fbx"}}) {
    const std::string model = dir + "/rig" + ext, out = dir + "/on" + ext;
    ASSERT_EQ(exporter.Export(scene, format, model), aiReturn_SUCCESS) << exporter.GetErrorString();
    std::string log;
    ASSERT_EQ(test::run_cli("dance --music " + dir + "/song.wav --motion " + dir + "/clips --quiet --skeleton " + model +
                                " --bvh " + out + ".bvh --gltf " + out + ".glb",
                            &log),
              0)
        << log;
    tinygltf::Model m;
    tinygltf::TinyGLTF io;
    std::string err, warn;
    ASSERT_TRUE(io.LoadBinaryFromFile(&m, &err, &warn, out + ".glb")) << err;
    EXPECT_GE(m.meshes.size(), 1u) << ext;
    ASSERT_EQ(m.skins.size(), 1u) << ext;
    ASSERT_EQ(m.animations.size(), 1u) << ext;
    EXPECT_NE(m.asset.generator.find("rig" + std::string(ext)), std::string::npos) << m.asset.generator;
    // Animated nodes carry no matrix, and the inverse bind matrices are affine to the bit.
    for (int j : m.skins[0].joints) EXPECT_TRUE(m.nodes[j].matrix.empty()) << m.nodes[j].name;
    const auto& a = m.accessors[m.skins[0].inverseBindMatrices];
    const auto& v = m.bufferViews[a.bufferView];
    const float* ibm = reinterpret_cast<const float*>(m.buffers[0].data.data() + v.byteOffset + a.byteOffset);
    for (size_t i = 0; i < a.count; ++i) EXPECT_EQ(ibm[16 * i + 15], 1.0f) << ext << " joint " << i;
    // The skinned joints follow the BVH on the same rig (both in the rig's units: centimetres).
    const BvhClip bvh = read_bvh(out + ".bvh");
    const MotionClip rig = load_rig(model, MotionParams{});
    std::map<std::string, int> node;
    for (size_t i = 0; i < m.nodes.size(); ++i) node[m.nodes[i].name] = static_cast<int>(i);
    std::vector<glm::dmat4> w;
    double worst = 0;
    for (int64_t f = 0; f < bvh.frames; f += 11) {
      forward_kinematics(bvh, f, w);
      const auto pos = gltf_world_positions(m, static_cast<size_t>(f));
      for (int k = 0; k < kModelJoints; ++k) {
        const int j = rig.mapping.joint[k];
        ASSERT_TRUE(node.count(bvh.joints[j].name)) << bvh.joints[j].name;
        worst = std::max(worst, glm::length(pos[node[bvh.joints[j].name]] - glm::dvec3(w[j][3]) * rig.mapping.scale));
      }
    }
    EXPECT_LT(worst, 0.01) << ext << ": metres";
    // What users open it with: the Khronos validator finds no error (Assimp's conversion leaves
    // infos and one warning of its own: the skinned mesh's node is not a scene root), and three.js
    // plays it for the song's length with every bone.
    if (test::web_clients_ready()) {
      const nlohmann::json r = test::run_node("validate_gltf.mjs " + out + ".glb");
      EXPECT_EQ(r.value("errors", -1), 0) << ext << ": " << r.dump(1);
      const nlohmann::json p = test::run_node("play_gltf.mjs " + out + ".glb");
      EXPECT_NEAR(p.value("duration", 0.0), (bvh.frames - 1) * bvh.frame_time, 0.05) << p.dump();
      EXPECT_EQ(p.value("bones", 0), static_cast<int>(bvh.joints.size())) << p.dump();
    } else if (test::in_ci()) {
      ADD_FAILURE() << "CI=true but the npm clients are not installed in " << test::web_dir();
    }
    for (const auto& e : std::filesystem::directory_iterator(dir))
      EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
  }
}

// A rig whose thighs and shins are 20% longer than the library's (a real clip's skeleton, edited):
// the cleanup runs again on the dance as the rig plays it. Measured from the BVHs as any clip is,
// the rig's feet are held less well than the library skeleton's, by what its own proportions add.
// That excess is bounded (as a ratio it grows as the skeleton's own feet improve), and the bound
// against the uncleaned rig shows the cleanup working on the rig's own legs. Both over seeds 1-3:
// one dance's excess moves with anything that changes the choreography (seed 1 alone: 0.14 h/s,
// then 0.13, then 0.17 when the passages' loudness was measured smoothed, with 0.13 and 0.11 for
// seeds 2 and 3).
TEST(Rig, ARigWithLongerLegsIsCleanedUpOnItsOwnLegs) {
  DG_REQUIRE_DATA(data);
  const std::string dir = test::temp_dir("rig-long-legs");
  std::filesystem::create_directories(dir + "/clips");
  for (const char* c : {"005_05", "005_06", "005_07", "005_13", "005_15"})
    std::filesystem::copy_file(data + "/bvh/cmu_05_dance_cc/" + std::string(c) + ".bvh", dir + "/clips/" + c + ".bvh");
  BvhClip rig = read_bvh(dir + "/clips/005_05.bvh");
  for (auto& j : rig.joints)
    if (j.name == "CC_Base_L_Calf" || j.name == "CC_Base_R_Calf" || j.name == "CC_Base_L_Foot" || j.name == "CC_Base_R_Foot")
      j.offset *= 1.2;
  write_bvh(dir + "/long_legs.bvh", rig);
  const std::string base = "dance --music " + data + "/audio_beats/gtzan/disco.00002.wav --motion " + dir + "/clips --quiet";
  auto slide = [](const std::string& path) { return motion_figures(load_motion_clip(path, MotionParams{}).poses, 30).foot_slide; };
  double own = 0, on_rig = 0, raw = 0;
  for (int seed : {1, 2, 3}) {
    const std::string run = base + " --seed " + std::to_string(seed), tag = std::to_string(seed) + ".bvh";
    std::string log;
    ASSERT_EQ(test::run_cli(run + " --bvh " + dir + "/own" + tag, &log), 0) << log;
    ASSERT_EQ(test::run_cli(run + " --skeleton " + dir + "/long_legs.bvh --bvh " + dir + "/rig" + tag, &log), 0) << log;
    ASSERT_EQ(test::run_cli(run + " --skeleton " + dir + "/long_legs.bvh --bvh " + dir + "/raw" + tag + " --no-foot-cleanup", &log), 0) << log;
    own += slide(dir + "/own" + tag) / 3, on_rig += slide(dir + "/rig" + tag) / 3, raw += slide(dir + "/raw" + tag) / 3;
  }
  std::cout << "foot slide from the BVH, seeds 1-3: own skeleton " << own << " h/s, the long-legged rig " << on_rig
            << ", that rig without the cleanup " << raw << "\n";
  EXPECT_LT(on_rig - own, 0.15);
  EXPECT_LT(on_rig, 0.85 * raw);
}

TEST(Rig, ARigThatLacksBodyModelJointsIsRefusedByName) {
  const std::string dir = test::temp_dir("rig-bad");
  std::ofstream(dir + "/arm.bvh") << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition "
                                     "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 "
                                     "Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
                                     "MOTION\nFrames: 1\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n";
  try {
    load_rig(dir + "/arm.bvh", MotionParams{});
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("arm.bvh"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("left_knee"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dg
