// The motion graph: tiled similarity with fused extraction against brute force, transitions,
// pruning, the graph file, and CPU-vs-Vulkan candidates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "assets/demo_motion.h"
#include "host/util/error.h"
#include "host/graph/candidates.h"
#include "host/graph/descriptors.h"
#include "host/graph/graph_file.h"
#include "host/graph/motion_graph.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

MotionLibrary demo_library() {
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  lib.index();
  return lib;
}

// A clip with 5 mm of noise on every joint of every frame.
MotionClip noisy_copy(MotionClip c, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, 0.005);
  for (auto& pose : c.poses)
    for (auto& j : pose) j += glm::dvec3(noise(rng), noise(rng), noise(rng));
  derive_from_poses(c, MotionParams{});
  return c;
}

// The demo clips and a noisy copy of each: near-duplicates give frames many more local maxima
// than a per-frame cap keeps, as large real libraries do.
MotionLibrary demo_library_with_noisy_copy() {
  MotionLibrary lib = demo_library();
  std::mt19937 rng(11);
  const size_t originals = lib.clips.size();
  for (size_t i = 0; i < originals; ++i) lib.clips.push_back(noisy_copy(lib.clips[i], rng));
  lib.index();
  return lib;
}

std::set<std::pair<uint32_t, uint32_t>> pairs(const std::vector<Transition>& c) {
  std::set<std::pair<uint32_t, uint32_t>> s;
  for (auto& x : c) s.insert({x.from, x.to});
  return s;
}

// Brute force in double precision over the whole matrix. Float GEMMs of different blockings
// round differently (about 1e-6 of |x||y|), so a pair within 1e-4 of the threshold or of a
// neighbour's value may flip between them; only such pairs may differ.
struct BruteForceMaxima {
  std::map<std::pair<uint32_t, uint32_t>, double> maxima;  // with their similarity
  std::map<std::pair<uint32_t, uint32_t>, double> borderline;
};

// The maxima of rows [row_begin, row_end) (all rows by default): the matrix is computed for those
// rows and their neighbours only.
BruteForceMaxima brute_force_maxima(const MotionLibrary& lib, const GraphParams& p, int64_t row_begin = 0,
                                    int64_t row_end = -1) {
  const int64_t n = lib.frames();
  if (row_end < 0) row_end = n;
  const auto d = pose_descriptors(lib, p.alpha);
  const int64_t s0 = std::max<int64_t>(0, row_begin - 1), s1 = std::min(n, row_end + 1);
  std::vector<double> rows_of_S((s1 - s0) * n);
  for (int64_t i = s0; i < s1; ++i)
    for (int64_t j = 0; j < n; ++j) {
      double v = 0;
      for (int k = 0; k < kDescriptorDim; ++k) v += double(d[i * kDescriptorDim + k]) * d[j * kDescriptorDim + k];
      rows_of_S[(i - s0) * n + j] = v;
    }
  // S[i * n + j] for rows s0 .. s1 - 1.
  const double* S = rows_of_S.data() - s0 * n;
  std::vector<int> clip(n);
  for (size_t c = 0; c < lib.clips.size(); ++c)
    for (size_t f = 0; f < lib.clips[c].size(); ++f) clip[lib.offset[c] + f] = static_cast<int>(c);
  const int64_t gap = 30;
  BruteForceMaxima out;
  for (int64_t i = row_begin; i < row_end; ++i)
    for (int64_t j = 0; j < n; ++j) {
      if (i == j || (clip[i] == clip[j] && std::llabs(i - j) < gap)) continue;
      const double v = S[i * n + j];
      if (v < p.threshold - 1e-4) continue;
      bool mx = v >= p.threshold, close = std::abs(v - p.threshold) < 1e-4;
      for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj) {
          if (!di && !dj) continue;
          const int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n || clip[a] != clip[i] || clip[b] != clip[j]) continue;
          const double w = S[a * n + b];
          if (w > v) mx = false;
          if (std::abs(w - v) < 1e-4) close = true;
        }
      if (close) out.borderline[{static_cast<uint32_t>(i), static_cast<uint32_t>(j)}] = v;
      else if (mx) out.maxima[{static_cast<uint32_t>(i), static_cast<uint32_t>(j)}] = v;
    }
  return out;
}

TEST(Graph, TiledExtractionMatchesBruteForceAcrossTileBorders) {
  MotionLibrary lib = demo_library();
  GraphParams p;
  p.max_out = 1000;  // no per-frame cap, so the sets are comparable
  auto cpu = compute::make_cpu_backend();
  const BruteForceMaxima bf = brute_force_maxima(lib, p);
  ASSERT_GT(bf.maxima.size(), 100u);
  for (int tile : {64, 100, 1024, 4096}) {
    p.tile = tile;
    auto got = pairs(similarity_candidates(lib, p, 30, *cpu));
    int differ = 0;
    for (auto& x : got) differ += !bf.maxima.count(x) && !bf.borderline.count(x);
    for (auto& x : bf.maxima) differ += !got.count(x.first);
    EXPECT_EQ(differ, 0) << "tile " << tile;
  }
}

// A library of more tile rows than a band of the pass (kDescriptorBandRows): the descriptor
// blocks it computes, drops and computes again give the maxima brute force gives, on the rows at
// the band's borders and at the library's end.
TEST(Graph, DescriptorBlocksComputedPerBandGiveTheBruteForceMaxima) {
  MotionLibrary lib;
  const MotionLibrary demo = demo_library();
  std::mt19937 rng(5);
  const int tile = 64;
  while (lib.frames() < (kDescriptorBandRows + 6) * tile) {
    for (const MotionClip& original : demo.clips) lib.clips.push_back(noisy_copy(original, rng));
    lib.index();
  }
  GraphParams p;
  p.max_out = 1000;
  p.tile = tile;
  auto cpu = compute::make_cpu_backend();
  CandidateStats stats;
  const auto got_all = pairs(similarity_candidates(lib, p, 30, *cpu, {}, &stats));
  const int64_t tile_rows = (lib.frames() + tile - 1) / tile;
  ASSERT_GT(tile_rows, kDescriptorBandRows + 1);
  EXPECT_GT(stats.descriptor_blocks_computed, tile_rows) << "the blocks were never dropped and computed again";
  const int64_t border = kDescriptorBandRows * tile;
  for (auto [r0, r1] : {std::pair<int64_t, int64_t>{0, 2 * tile}, {border - 2 * tile, border + 2 * tile},
                        {lib.frames() - 2 * tile, lib.frames()}}) {
    const BruteForceMaxima bf = brute_force_maxima(lib, p, r0, r1);
    ASSERT_GT(bf.maxima.size(), 10u);
    int differ = 0;
    for (auto& x : got_all)
      if (x.first >= r0 && x.first < r1) differ += !bf.maxima.count(x) && !bf.borderline.count(x);
    for (auto& x : bf.maxima) differ += !got_all.count(x.first);
    EXPECT_EQ(differ, 0) << "rows " << r0 << " .. " << r1;
  }
}

// pose_descriptor_rows gives the rows of pose_descriptors for any range, across clip borders.
TEST(Graph, DescriptorRowsAreThoseOfTheWholeLibrary) {
  const MotionLibrary lib = demo_library();
  const auto whole = pose_descriptors(lib, 0.3);
  const int64_t n = lib.frames();
  ASSERT_GT(lib.clips.size(), 2u);
  for (auto [a, b] : {std::pair<int64_t, int64_t>{0, n}, {lib.offset[1] - 3, lib.offset[2] + 5}, {n - 1, n}, {7, 8}}) {
    std::vector<float> part((b - a) * kDescriptorDim);
    pose_descriptor_rows(lib, 0.3, a, b, part.data());
    EXPECT_TRUE(std::equal(part.begin(), part.end(), whole.begin() + a * kDescriptorDim)) << a << " .. " << b;
  }
}

// With a small per-frame cap the rows fill early and the pass filters pairs by each full row's
// worst kept similarity before queueing them: every frame must still keep exactly its best
// candidates (most similar first, ties to the lower target), whatever the tiling.
TEST(Graph, PerFrameCapKeepsEachFramesBestWhateverTheTiling) {
  MotionLibrary lib = demo_library_with_noisy_copy();
  GraphParams p;
  p.max_out = 1;  // the pass keeps 4 * max_out per frame
  const size_t keep = 4;
  auto cpu = compute::make_cpu_backend();
  const BruteForceMaxima bf = brute_force_maxima(lib, p);
  // Per source frame: its maxima sorted best first. A frame is not compared where rounding
  // could decide its kept set: the keep-th and the next within 1e-3, or a borderline pair
  // (one that may or may not be a maximum) within 1e-3 of the keep-th or above it.
  std::map<uint32_t, std::vector<std::pair<double, uint32_t>>> rows;
  for (auto& [pr, v] : bf.maxima) rows[pr.first].push_back({v, pr.second});
  std::map<uint32_t, double> best_borderline;
  for (auto& [pr, v] : bf.borderline) {
    auto [it, fresh] = best_borderline.try_emplace(pr.first, v);
    if (!fresh) it->second = std::max(it->second, v);
  }
  std::map<uint32_t, std::set<uint32_t>> expected;
  int full_rows = 0;
  for (auto& [from, list] : rows) {
    std::sort(list.begin(), list.end(), [](auto& a, auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
    if (list.size() <= keep) continue;
    const double kth = list[keep - 1].first;
    if (kth - list[keep].first < 1e-3) continue;
    if (best_borderline.count(from) && best_borderline[from] > kth - 1e-3) continue;
    ++full_rows;
    for (size_t k = 0; k < keep; ++k) expected[from].insert(list[k].second);
  }
  ASSERT_GT(full_rows, 100) << "too few frames have more candidates than the cap for this test to mean anything";
  for (int tile : {64, 100, 1024}) {
    p.tile = tile;
    std::map<uint32_t, std::set<uint32_t>> got;
    for (auto& c : similarity_candidates(lib, p, 30, *cpu)) got[c.from].insert(c.to);
    int differ = 0;
    for (auto& [from, want] : expected) differ += got[from] != want;
    EXPECT_EQ(differ, 0) << "tile " << tile << ": frames whose kept candidates differ from the brute-force best " << keep;
  }
}

TEST(Graph, PrunedGraphHasNoDeadEndsAndIsStronglyConnected) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = build_motion_graph(demo_library(), GraphParams{}, MotionParams{}, *cpu);
  const int64_t n = g.library.frames();
  int64_t start = -1, members = 0;
  for (int64_t f = 0; f < n; ++f) {
    if (!g.in_component[f]) continue;
    ++members;
    if (start < 0) start = f;
    auto [b, e] = g.out(f);
    EXPECT_TRUE(g.next_in_clip(f) >= 0 || b != e) << "dead end at " << f;
    for (auto* t = b; t != e; ++t) EXPECT_TRUE(g.in_component[t->to]);
  }
  // Forward and backward reachability from one member cover every member.
  std::vector<std::vector<int64_t>> fwd(n), bwd(n);
  for (int64_t f = 0; f < n; ++f) {
    if (!g.in_component[f]) continue;
    auto add = [&](int64_t a, int64_t b) { fwd[a].push_back(b), bwd[b].push_back(a); };
    if (g.next_in_clip(f) >= 0) add(f, g.next_in_clip(f));
    auto [b, e] = g.out(f);
    for (auto* t = b; t != e; ++t) add(f, t->to);
  }
  for (auto* adj : {&fwd, &bwd}) {
    std::vector<char> seen(n, 0);
    std::vector<int64_t> stack = {start};
    seen[start] = 1;
    int64_t count = 0;
    while (!stack.empty()) {
      const int64_t v = stack.back();
      stack.pop_back();
      ++count;
      for (int64_t w : (*adj)[v])
        if (!seen[w]) seen[w] = 1, stack.push_back(w);
    }
    EXPECT_EQ(count, members);
  }
  EXPECT_EQ(members, g.stats.component_frames);
}

// Every `stride`-th transition of g turns its links, lifts its root and tilts its body no faster
// than the data's maxima, and its duration is the shortest that does.
void expect_transitions_within_limits(const MotionGraph& g, size_t stride) {
  ASSERT_FALSE(g.transitions.empty());
  for (size_t i = 0; i < g.transitions.size(); i += stride) {
    const Transition& t = g.transitions[i];
    auto v = transition_links(g.library, t.from, t.to, t.duration);
    // The ends are the two poses.
    auto [ca, fa] = g.library.locate(t.from);
    auto [cb, fb] = g.library.locate(t.to);
    for (int l = 0; l < kLinks; ++l) {
      EXPECT_NEAR(glm::length(v[0][l] - g.library.clips[ca].links[fa][l]), 0, 1e-9);
      EXPECT_NEAR(glm::length(v[t.duration][l] - g.library.clips[cb].links[fb][l]), 0, 1e-9);
    }
    for (int f = 0; f < t.duration; ++f)
      for (int l = 0; l < kLinks; ++l) {
        const double a = std::acos(std::clamp(glm::dot(v[f][l], v[f + 1][l]), -1.0, 1.0)) * 30;
        EXPECT_LE(a, g.limits.omega[l] * (1 + 1e-6));
      }
    // The root's height changes no faster than the data's (a cubic peaks at 1.5 x its mean rate).
    const double rise = std::abs(g.library.clips[cb].frames[fb].t.y - g.library.clips[ca].frames[fa].t.y);
    EXPECT_LE(1.5 * rise * 30 / t.duration, g.limits.rise * (1 + 1e-9));
    // So does its lean (the body frame's tilt, blended by a smoothstep: 1.5 x its mean rate).
    const double tilt = tilt_angle(g.library.clips[ca].frames[fa].R, g.library.clips[cb].frames[fb].R);
    EXPECT_LE(1.5 * tilt * 30 / t.duration, g.limits.tilt * (1 + 1e-9));
    // The one-pair search (each frame's heading-free body frame taken when asked) finds the
    // build's duration (taken ahead for the whole library).
    EXPECT_EQ(transition_duration(g.library, t.from, t.to, g.limits, 3, 45), t.duration);
    // And the duration is the shortest that does so.
    if (t.duration > 3) {
      EXPECT_EQ(transition_duration(g.library, t.from, t.to, g.limits, 3, t.duration - 1), 0);
    }
  }
}

TEST(Graph, TransitionsKeepAngularSpeedsWithinTheDataMaximum) {
  auto cpu = compute::make_cpu_backend();
  expect_transitions_within_limits(build_motion_graph(demo_library(), GraphParams{}, MotionParams{}, *cpu), 17);
}

// The same on real dance capture, every transition: its leans and rises are what bound many of
// its durations (the demo's figure barely leans).
TEST(Graph, RealTransitionsKeepTheDataMaxima) {
  DG_REQUIRE_DATA(data);
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (const auto& f : find_bvh_files({data + "/bvh/cmu_05_dance_cc"})) lib.clips.push_back(load_motion_clip(f, MotionParams{}));
  lib.index();
  expect_transitions_within_limits(build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu), 1);
}

// Two stances with both feet planted: the left foot forward and the right back, and the mirror.
// A transition between them would slide both feet past each other, so the graph has none; the
// same stance, or one with a lifted foot, passes.
TEST(Graph, FeetPlantedApartCannotBeJoined) {
  auto stance = [](double left_z, bool right_planted) {
    MotionClip c;
    c.name = "stance";
    c.fps = 30;
    c.body_height = 1.7;
    for (int f = 0; f < 10; ++f) {
      Pose p{};
      p[kHips] = glm::dvec3(0, 0.95, 0), p[kChest] = glm::dvec3(0, 1.25, 0), p[kNeck] = glm::dvec3(0, 1.5, 0);
      p[kHead] = glm::dvec3(0, 1.7, 0);
      p[kLShoulder] = glm::dvec3(0.18, 1.45, 0), p[kRShoulder] = glm::dvec3(-0.18, 1.45, 0);
      p[kLThigh] = glm::dvec3(0.1, 0.93, 0), p[kRThigh] = glm::dvec3(-0.1, 0.93, 0);
      p[kLAnkle] = glm::dvec3(0.1, 0.08, left_z), p[kRAnkle] = glm::dvec3(-0.1, 0.08, -left_z);
      c.poses.push_back(p);
      c.frames.push_back(body_frame(p.data()));
    }
    c.contacts[0].assign(10, 1);
    c.contacts[1].assign(10, right_planted ? 1 : 0);
    return c;
  };
  MotionLibrary lib;
  lib.clips = {stance(0.25, true), stance(-0.25, true), stance(-0.25, false), stance(0.22, true)};
  lib.index();
  const double tol = GraphParams{}.stance_tolerance;
  EXPECT_FALSE(stance_holds(lib, 0, 10 + 5, tol)) << "left forward to left back, both feet planted";
  EXPECT_FALSE(stance_holds(lib, 10 + 5, 0, tol));
  EXPECT_TRUE(stance_holds(lib, 0, 5, tol)) << "the same stance";
  EXPECT_TRUE(stance_holds(lib, 0, 30 + 5, tol)) << "6 cm apart: within the tolerance";
  EXPECT_TRUE(stance_holds(lib, 0, 20 + 5, tol)) << "the right foot is lifted: the root can travel over the left";
}

TEST(Graph, NoTransitionAboveThresholdSaysWhichThresholdWould) {
  auto cpu = compute::make_cpu_backend();
  GraphParams p;
  p.threshold = 999;
  try {
    build_motion_graph(demo_library(), p, MotionParams{}, *cpu);
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("try --threshold"), std::string::npos) << m;
  }
}

class GraphFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::temp_dir("graphfile");
    for (auto& c : assets::make_demo_motion_library()) write_bvh(dir + "/" + c.name + ".bvh", c.bvh);
  }
  MotionGraph build() {
    MotionLibrary lib;
    for (auto& f : find_bvh_files({dir})) lib.clips.push_back(load_motion_clip(f, MotionParams{}));
    auto cpu = compute::make_cpu_backend();
    return build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  }
  std::string dir;
};

TEST_F(GraphFile, SaveLoadRoundTrip) {
  MotionGraph g = build();
  save_motion_graph(dir + "/lib.dgraph", g);
  MotionGraph h = load_motion_graph(dir + "/lib.dgraph");
  ASSERT_EQ(g.transitions.size(), h.transitions.size());
  for (size_t i = 0; i < g.transitions.size(); ++i) {
    EXPECT_EQ(g.transitions[i].from, h.transitions[i].from);
    EXPECT_EQ(g.transitions[i].to, h.transitions[i].to);
    EXPECT_EQ(g.transitions[i].duration, h.transitions[i].duration);
  }
  EXPECT_EQ(g.in_component, h.in_component);
}

TEST_F(GraphFile, DamagedVersionedAndStaleFilesAreClearErrors) {
  MotionGraph g = build();
  const std::string path = dir + "/lib.dgraph";
  save_motion_graph(path, g);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto expect = [&](const std::string& content, const std::string& needle) {
    const std::string p2 = dir + "/x.dgraph";
    std::ofstream(p2, std::ios::binary) << content;
    try {
      load_motion_graph(p2);
      ADD_FAILURE() << needle;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
      EXPECT_NE(std::string(e.what()).find("x.dgraph: "), std::string::npos) << e.what();  // names the file
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  std::string damaged = bytes;
  damaged[bytes.size() / 2] ^= 0x5a;
  expect(damaged, "damaged");
  std::string version = bytes;
  version[8] = 99;
  expect(version, "version 99");
  expect(bytes.substr(0, 30), "damaged");  // truncated: the checksum no longer matches
  expect("hello", "not a dancegraph motion-graph file");
  // A changed source clip.
  { std::ofstream(dir + "/wave_slow.bvh", std::ios::app) << "\n"; }
  try {
    load_motion_graph(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has changed"), std::string::npos) << e.what();
  }
}

TEST(Graph, ClipsOfDifferentSkeletonsCombine) {
  DG_REQUIRE_DATA(data);
  MotionLibrary lib = demo_library();
  lib.clips.push_back(load_motion_clip(data + "/bvh/cmu_05_dance_cc/005_02.bvh", MotionParams{}));
  lib.clips.push_back(load_motion_clip(data + "/bvh/bandai_namco_ds1/dataset-1_dance-short_normal_001.bvh", MotionParams{}));
  lib.index();
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  // Some transitions join clips of different skeletons.
  int cross = 0;
  for (auto& t : g.transitions)
    cross += g.library.clips[g.library.locate(t.from).first].skeleton.joints.size() !=
             g.library.clips[g.library.locate(t.to).first].skeleton.joints.size();
  EXPECT_GT(cross, 0);
}

// Vulkan and CPU give the same candidates on real clips. Similarities agree to the kernel's
// tolerance (1e-5 of |x||y|, i.e. about 3e-4 here, where |x|^2 is about 17 + the velocity
// term), so a candidate whose value lies within 1e-3 of the threshold or of one of its
// neighbours may legitimately flip; those are excluded from the comparison.
TEST(conformance, GraphCandidatesCpuVsVulkanOnRealClips) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  MotionLibrary lib;
  std::string data = test::data_dir();
  if (!data.empty()) {
    for (const char* f : {"005_02.bvh", "005_03.bvh", "005_11.bvh"})
      lib.clips.push_back(load_motion_clip(data + "/bvh/cmu_05_dance_cc/" + f, MotionParams{}));
  } else {
    if (test::in_ci()) FAIL() << "CI=true but ../shared/data is missing";
    lib = demo_library();
  }
  lib.index();
  GraphParams p;
  p.max_out = 1000;
  p.tile = 256;
  auto cpu = compute::make_cpu_backend();
  auto a = similarity_candidates(lib, p, 30, *cpu);
  auto b = similarity_candidates(lib, p, 30, *vkb);
  const auto d = pose_descriptors(lib, p.alpha);
  const int64_t n = lib.frames();
  auto sim = [&](int64_t i, int64_t j) {
    double s = 0;
    for (int k = 0; k < kDescriptorDim; ++k) s += double(d[i * kDescriptorDim + k]) * d[j * kDescriptorDim + k];
    return s;
  };
  auto borderline = [&](uint32_t i, uint32_t j) {
    const double v = sim(i, j);
    if (std::abs(v - p.threshold) < 1e-3) return true;
    for (int di = -1; di <= 1; ++di)
      for (int dj = -1; dj <= 1; ++dj) {
        const int64_t x = int64_t(i) + di, y = int64_t(j) + dj;
        if ((di || dj) && x >= 0 && y >= 0 && x < n && y < n && std::abs(sim(x, y) - v) < 1e-3) return true;
      }
    return false;
  };
  auto sa = pairs(a), sb = pairs(b);
  int differ = 0;
  for (auto& x : sa)
    if (!sb.count(x) && !borderline(x.first, x.second)) ++differ;
  for (auto& x : sb)
    if (!sa.count(x) && !borderline(x.first, x.second)) ++differ;
  EXPECT_EQ(differ, 0);
  EXPECT_GT(sa.size(), 50u);
}

// A vector row prefilter and its portable twin mark the same columns and find the same maximum
// on random rows, with random needs, clip boundaries and spans of every length mod 16.
void expect_prefilter_matches_portable(float (*vector_prefilter)(const RowScan&, std::vector<int64_t>&)) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(10.0f, 20.0f);
  int cases = 0, marked_total = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int64_t width = 1 + trial % 70, j0 = 1 + trial % 5, c1 = j0 + width, hc1 = c1 + (trial % 2);
    std::vector<float> row(hc1 + 1), col_need(hc1 + 1);
    std::vector<uint8_t> interior(hc1 + 1);
    for (int64_t j = 0; j <= hc1; ++j) {
      // Plateaus (equal neighbours) test the strict and non-strict sides.
      row[j] = (trial % 3 == 0 && j > 0 && rng() % 4 == 0) ? row[j - 1] : u(rng);
      col_need[j] = rng() % 3 ? 16.0f : u(rng);
      interior[j] = rng() % 8 != 0;
    }
    interior[hc1 - 1] = 0;  // the contract: a frame whose right neighbour is past the halo is not interior
    RowScan s;
    s.row = row.data();
    s.j0 = j0, s.c1 = c1, s.hc1 = hc1;
    s.threshold = 16.0f;
    s.row_need = trial % 4 ? 16.0f : u(rng);
    s.col_need = col_need.data();
    s.interior = interior.data();
    std::vector<int64_t> a, b;
    const float ma = prefilter_row_portable(s, a), mb = vector_prefilter(s, b);
    ASSERT_EQ(ma, mb) << "trial " << trial;
    // The portable prefilter skips a row whose maximum is below the threshold outright.
    if (ma >= s.threshold) ASSERT_EQ(a, b) << "trial " << trial;
    else ASSERT_TRUE(a.empty());
    ++cases;
    marked_total += static_cast<int>(a.size());
  }
  EXPECT_EQ(cases, 400);
  EXPECT_GT(marked_total, 500);
}

TEST(Graph, Avx512PrefilterMatchesPortableTwin) {
  if (!have_avx512_prefilter()) GTEST_SKIP() << "this build does not target AVX-512 (only the portable prefilter exists)";
  expect_prefilter_matches_portable(prefilter_row_avx512);
}

TEST(Graph, Avx2PrefilterMatchesPortableTwin) {
  if (!have_avx2_prefilter()) GTEST_SKIP() << "this build does not target AVX2";
  expect_prefilter_matches_portable(prefilter_row_avx2);
}

// The per-row top-k keeps each row's best under the total order (similarity, then smaller
// target), whatever the order of insertion, and its bar is the worst kept similarity.
TEST(Graph, RowTopKKeepsTheBestUnderATotalOrder) {
  std::mt19937 rng(3);
  std::vector<Transition> all;
  for (uint32_t from = 0; from < 20; ++from)
    for (uint32_t to = 0; to < 30; ++to) all.push_back({from, to, 0, static_cast<float>(rng() % 7)});  // many ties
  for (int order = 0; order < 3; ++order) {
    std::shuffle(all.begin(), all.end(), rng);
    RowTopK top(20, 5);
    for (auto& t : all) top.insert(t);
    auto kept = top.collect();
    ASSERT_EQ(kept.size(), 100u);
    for (uint32_t from = 0; from < 20; ++from) {
      std::vector<Transition> want;
      for (auto& t : all)
        if (t.from == from) want.push_back(t);
      std::sort(want.begin(), want.end(), [](const Transition& a, const Transition& b) {
        return a.similarity != b.similarity ? a.similarity > b.similarity : a.to < b.to;
      });
      std::set<uint32_t> want_to, got_to;
      for (int k = 0; k < 5; ++k) want_to.insert(want[k].to);
      for (auto& t : kept)
        if (t.from == from) got_to.insert(t.to);
      EXPECT_EQ(got_to, want_to) << "row " << from;
      EXPECT_EQ(top.bar(from), want[4].similarity);
    }
    // A packed copy inserted into an empty top-k of as many rows gives the same rows; the packed
    // top-k of half the candidates inserted into one holding the other half gives the top-k of all
    // (how an MPI rank's candidates meet rank 0's).
    RowTopK copy(20, 5), both_halves(20, 5);
    {
      RowTopK source(20, 5), first_half(20, 5);
      for (auto& t : all) source.insert(t);
      std::vector<uint8_t> packed;
      source.pack_rows(0, 20, packed);
      EXPECT_EQ(copy.insert_packed(packed.data(), packed.size()), packed.size());
      RowTopK truncated(20, 5), fewer_rows(19, 5);
      EXPECT_THROW(truncated.insert_packed(packed.data(), packed.size() - 1), std::logic_error);
      EXPECT_THROW(fewer_rows.insert_packed(packed.data(), packed.size()), std::logic_error);
      for (size_t i = 0; i < all.size(); ++i) (i % 2 ? first_half : both_halves).insert(all[i]);
      // In messages of a few rows, into one buffer (as MPI ranks send them).
      std::vector<uint8_t> message;
      for (int64_t f = 0; f < 20; f += 7) {
        first_half.pack_rows(f, std::min<int64_t>(20, f + 7), message);
        EXPECT_EQ(both_halves.insert_packed(message.data(), message.size()), message.size());
      }
    }
    const auto copied = copy.collect(), both = both_halves.collect();
    ASSERT_EQ(copied.size(), kept.size());
    ASSERT_EQ(both.size(), kept.size());
    for (uint32_t from = 0; from < 20; ++from) {
      std::set<uint32_t> want_to, copied_to, both_to;
      for (auto& t : kept)
        if (t.from == from) want_to.insert(t.to);
      for (auto& t : copied)
        if (t.from == from) copied_to.insert(t.to);
      for (auto& t : both)
        if (t.from == from) both_to.insert(t.to);
      EXPECT_EQ(copied_to, want_to) << "row " << from;
      EXPECT_EQ(both_to, want_to) << "row " << from;
    }
    // take() gives what collect() does (each with its source frame and similarity).
    const auto taken = top.take();
    ASSERT_EQ(taken.size(), kept.size());
    for (size_t i = 0; i < kept.size(); ++i) {
      EXPECT_EQ(taken[i].from, kept[i].from);
      EXPECT_EQ(taken[i].to, kept[i].to);
      EXPECT_EQ(taken[i].similarity, kept[i].similarity);
      EXPECT_EQ(taken[i].duration, 0);
    }
  }
}

// RowTopK::best hands over a row's k best under the total order (similarity, then smaller
// target), best first, whatever the order the candidates came in; fewer where the row has fewer.
// It leaves the row sorted, and candidates inserted after that still find the row's worst.
TEST(Graph, RowTopKHandsOverEachRowsBestInOrder) {
  std::mt19937 rng(11);
  std::vector<Transition> all;
  for (uint32_t from = 0; from < 40; ++from)
    for (uint32_t to = 0; to < 1 + from % 13; ++to) all.push_back({from, to, 0, static_cast<float>(rng() % 5)});
  for (int order = 0; order < 2; ++order) {
    std::shuffle(all.begin(), all.end(), rng);
    RowTopK top(40, 6);
    const size_t half = all.size() / 2;
    for (size_t i = 0; i < half; ++i) top.insert(all[i]);
    Transition first[6];
    for (uint32_t from = 0; from < 40; ++from) top.best(from, 6, first);
    for (size_t i = half; i < all.size(); ++i) top.insert(all[i]);
    for (uint32_t from = 0; from < 40; ++from) {
      std::vector<Transition> want;
      for (const Transition& t : all)
        if (t.from == from) want.push_back(t);
      std::sort(want.begin(), want.end(), [](const Transition& a, const Transition& b) {
        return a.similarity != b.similarity ? a.similarity > b.similarity : a.to < b.to;
      });
      want.resize(std::min<size_t>(want.size(), 4));
      Transition got[4];
      ASSERT_EQ(top.best(from, 4, got), static_cast<int>(want.size())) << "row " << from;
      for (size_t k = 0; k < want.size(); ++k) {
        EXPECT_EQ(got[k].from, from);
        EXPECT_EQ(got[k].to, want[k].to) << "row " << from << ", place " << k;
        EXPECT_EQ(got[k].similarity, want[k].similarity);
      }
    }
  }
}

// A library whose clips only stand (a T-pose with mocap noise) has no keyframes: the graph
// build says so, naming the cause, instead of dancing a still figure.
TEST(Graph, AStandingOnlyLibraryIsRefusedWithItsCause) {
  MotionLibrary lib;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.05);  // degrees: about a millimetre at the hands
  for (auto& dc : assets::make_demo_motion_library()) {
    BvhClip b = dc.bvh;
    for (int64_t f = 0; f < b.frames; ++f)
      for (int k = 0; k < b.channels; ++k) b.motion[f * b.channels + k] = b.motion[k] + noise(rng);
    lib.clips.push_back(make_motion_clip(b, dc.name, 0, MotionParams{}));
  }
  auto cpu = compute::make_cpu_backend();
  try {
    build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
    ADD_FAILURE() << "a still library was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("no keyframes"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stop-peak-floor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dg
