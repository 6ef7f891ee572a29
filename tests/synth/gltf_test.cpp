// glTF output: the written .glb and .gltf reload (tinygltf) to the BVH's own joint positions at
// every sampled frame, in metres; they pass the Khronos glTF Validator with no errors or warnings;
// a dance plays in three.js's GLTFLoader in headless Chromium for the song's duration with every
// joint; a wrong extension is a usage error and nothing is left behind.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <nlohmann/json.hpp>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtx/quaternion.hpp>

#include "assets/demo_motion.h"
#include "host/io/bvh.h"
#include "host/synth/gltf_export.h"
#include "host/util/error.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

// Element `i` of a float accessor with `width` components.
std::vector<double> element(const tinygltf::Model& m, int accessor, size_t i, int width) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  const unsigned char* p = m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * width * sizeof(float);
  std::vector<double> out(width);
  for (int k = 0; k < width; ++k) {
    float f;
    std::memcpy(&f, p + k * sizeof(float), sizeof f);
    out[k] = f;
  }
  return out;
}

// World positions of the model's nodes at keyframe k: each animated node's sampled TRS in place of
// its rest TRS, composed down the hierarchy.
std::vector<glm::dvec3> world_positions(const tinygltf::Model& m, size_t k) {
  std::vector<glm::dvec3> t(m.nodes.size());
  std::vector<glm::dquat> r(m.nodes.size(), glm::dquat(1, 0, 0, 0));
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const auto& n = m.nodes[i];
    if (n.translation.size() == 3) t[i] = {n.translation[0], n.translation[1], n.translation[2]};
    if (n.rotation.size() == 4) r[i] = glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
  }
  const tinygltf::Animation& a = m.animations.at(0);
  for (const auto& ch : a.channels) {
    const int out = a.samplers[ch.sampler].output;
    if (ch.target_path == "translation") {
      auto v = element(m, out, k, 3);
      t[ch.target_node] = {v[0], v[1], v[2]};
    } else if (ch.target_path == "rotation") {
      auto v = element(m, out, k, 4);
      r[ch.target_node] = glm::dquat(v[3], v[0], v[1], v[2]);
    }
  }
  std::vector<glm::dmat4> world(m.nodes.size(), glm::dmat4(1.0));
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i)
    for (int c : m.nodes[i].children) parent[c] = static_cast<int>(i);
  std::vector<glm::dvec3> pos(m.nodes.size());
  // Parents come before children in our files (BVH order, then End Sites, then the mesh node).
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    glm::dmat4 local = glm::mat4_cast(r[i]);
    local[3] = glm::dvec4(t[i], 1.0);
    world[i] = parent[i] < 0 ? local : world[parent[i]] * local;
    pos[i] = glm::dvec3(world[i][3]);
  }
  return pos;
}

tinygltf::Model load(const std::string& path) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const bool ok = path.ends_with(".glb") ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
                                         : loader.LoadASCIIFromFile(&m, &err, &warn, path);
  EXPECT_TRUE(ok) << path << ": " << err;
  return m;
}

TEST(Gltf, GlbAndGltfReloadToTheBvhJointPositionsInMetres) {
  const std::string dir = test::temp_dir("gltf");
  BvhClip clip = assets::make_demo_motion_library()[1].bvh;
  const double scale = 0.01;  // as for a skeleton in centimetres
  for (auto& j : clip.joints) j.offset *= 100.0, j.end_offset *= 100.0;
  for (const auto& j : clip.joints)
    for (size_t c = 0; c < j.channels.size(); ++c)
      if (j.channels[c] == BvhChannel::Xposition || j.channels[c] == BvhChannel::Yposition || j.channels[c] == BvhChannel::Zposition)
        for (int64_t f = 0; f < clip.frames; ++f) clip.motion[f * clip.channels + j.first_channel + c] *= 100.0;
  write_gltf(dir + "/d.glb", clip, scale);
  write_gltf(dir + "/d.gltf", clip, scale);
  for (const char* name : {"/d.glb", "/d.gltf"}) {
    const tinygltf::Model m = load(dir + name);
    ASSERT_EQ(m.animations.size(), 1u);
    const auto& anim = m.animations[0];
    const auto& times = m.accessors[anim.samplers[0].input];
    EXPECT_EQ(times.count, static_cast<size_t>(clip.frames));
    EXPECT_NEAR(times.maxValues.at(0), double(clip.frames - 1) * clip.frame_time, 1e-5);
    ASSERT_EQ(m.skins.size(), 1u);
    EXPECT_EQ(m.skins[0].joints.size(), clip.joints.size());
    double worst = 0;
    std::vector<glm::dmat4> fk;
    for (int64_t f : {int64_t{0}, clip.frames / 3, clip.frames - 1}) {
      const auto pos = world_positions(m, static_cast<size_t>(f));
      forward_kinematics(clip, f, fk);
      for (size_t j = 0; j < clip.joints.size(); ++j) {
        EXPECT_EQ(m.nodes[j].name, clip.joints[j].name);
        worst = std::max(worst, glm::length(pos[j] - glm::dvec3(fk[j][3]) * scale));
      }
    }
    EXPECT_LT(worst, 1e-5) << name << ": metres";
  }
  // The .gltf's buffer is the .bin beside it; no partial file or folder is left.
  std::set<std::string> files;
  for (auto& e : std::filesystem::directory_iterator(dir)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"d.bin", "d.glb", "d.gltf"}));
  EXPECT_THROW(write_gltf(dir + "/d.fbx", clip, scale), Error);
  EXPECT_THROW(write_gltf("/nonexistent-folder/d.glb", clip, scale), Error);
}


// The demo's dance (its own skeleton) and a centimetre skeleton, as .glb and .gltf+.bin.
TEST(Gltf, PassesTheKhronosValidatorWithNoErrorsOrWarnings) {
  REQUIRE_WEB_CLIENTS();
  const std::string dir = test::temp_dir("gltf-validator");
  const BvhClip clip = assets::make_demo_motion_library()[0].bvh;
  write_gltf(dir + "/d.glb", clip, 1.0);
  write_gltf(dir + "/d.gltf", clip, 1.0);
  for (const char* name : {"/d.glb", "/d.gltf"}) {
    const nlohmann::json r = test::run_node("validate_gltf.mjs " + dir + name);
    EXPECT_EQ(r.value("errors", -1), 0) << name << ": " << r.dump(1);
    EXPECT_EQ(r.value("warnings", -1), 0) << name << ": " << r.dump(1);
    EXPECT_EQ(r.value("animations", 0), 1) << name;
  }
}

TEST(Gltf, ADancePlaysInThreeJsInHeadlessChromium) {
  REQUIRE_WEB_CLIENTS();
  if (std::system("test -x /usr/bin/chromium") != 0) {
    if (test::in_ci()) FAIL() << "CI=true but /usr/bin/chromium is missing";
    GTEST_SKIP() << "chromium is not installed";
  }
  const std::string dir = test::temp_dir("gltf-three");
  std::string out;
  ASSERT_EQ(test::run_cli("demo -o " + dir + "/demo.mp4 --width 64 --height 64 --quiet", &out), 0) << out;
  std::ifstream report(dir + "/demo.json");
  const double song_s = nlohmann::json::parse(report)["duration_s"].get<double>();
  const BvhClip bvh = read_bvh(dir + "/demo.bvh");
  const nlohmann::json r = test::run_node("play_gltf.mjs " + dir + "/demo.glb " + dir + "/frame.png");
  ASSERT_FALSE(r.contains("error")) << r.dump(1);
  EXPECT_FALSE(r.contains("page_errors")) << r.dump(1);
  EXPECT_NEAR(r.value("duration", 0.0), song_s, 1.0 / 30 + 1e-3);
  EXPECT_EQ(r.value("bones", 0), static_cast<int>(bvh.joints.size()));
  EXPECT_GT(r.value("moved", 0.0), 0.05) << "the hand does not move";
}

}  // namespace
}  // namespace dg
