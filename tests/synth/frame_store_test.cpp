// The dance's frames in blocks (frame_store.h): what goes to the temporary file comes back, the
// stages give the same frames from a store that keeps three blocks in memory as from one that
// holds them all, and a full disk or a missing temporary folder is an output error.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "assets/demo_motion.h"
#include "host/graph/motion_graph.h"
#include "host/motion/figures.h"
#include "host/io/audio.h"
#include "host/pipeline/dance_pipeline.h"
#include "host/synth/frame_store.h"
#include "host/util/error.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

OutputFrame random_frame(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-2, 2);
  OutputFrame f;
  for (auto& p : f.joints) p = glm::dvec3(u(rng), u(rng), u(rng));
  f.body.t = glm::dvec3(u(rng), u(rng), u(rng));
  f.body.R[1] = glm::dvec3(u(rng), 0, u(rng));
  f.mc_stop = static_cast<float>(u(rng));
  f.mc_intensity = static_cast<float>(u(rng));
  return f;
}

bool same(const OutputFrame& a, const OutputFrame& b) { return std::memcmp(&a, &b, sizeof(OutputFrame)) == 0; }

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

TEST(FrameStore, EveryFrameComesBackFromItsFileInAnyOrderWithItsChanges) {
  std::mt19937 rng(7);
  std::vector<OutputFrame> truth;
  FrameStore store(BlockLimits{8, 3});  // 3 blocks of 8 frames in memory
  for (int i = 0; i < 203; ++i) {
    truth.push_back(random_frame(rng));
    store.push_back(truth.back());
  }
  ASSERT_EQ(store.size(), truth.size());
  ASSERT_TRUE(store.spilled());
  const FrameStore& read = store;
  for (size_t i = 0; i < truth.size(); ++i) ASSERT_TRUE(same(read[i], truth[i])) << "forward " << i;
  for (size_t i = truth.size(); i-- > 0;) ASSERT_TRUE(same(read[i], truth[i])) << "backward " << i;
  std::uniform_int_distribution<size_t> pick(0, truth.size() - 1);
  for (int k = 0; k < 2000; ++k) {
    const size_t i = pick(rng);
    if (k % 3 == 0) {  // a change through the mutable access must survive the block's eviction
      truth[i] = random_frame(rng);
      store[i] = truth[i];
    }
    ASSERT_TRUE(same(read[i], truth[i])) << "random " << i;
  }
  // A frame read, then another frame of its block changed: the read does not lose the change.
  const OutputFrame keep = random_frame(rng);
  (void)read[40];
  store[41] = keep;
  for (size_t i = 0; i < truth.size(); i += 8) (void)read[i];  // every block, so block 5 leaves
  ASSERT_TRUE(same(read[41], keep));
  truth[41] = keep;

  FrameStore copy = store;  // its own file
  copy[0] = random_frame(rng);
  ASSERT_TRUE(same(store[0], truth[0]));
  FrameStore moved = std::move(store);
  const std::vector<OutputFrame> back = moved.to_vector();
  ASSERT_EQ(back.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) ASSERT_TRUE(same(back[i], truth[i])) << "moved " << i;
  for (size_t i = 1; i < truth.size(); ++i) ASSERT_TRUE(same(copy[i], truth[i])) << "copy " << i;

  FrameStore held(BlockLimits{8, 0});  // no limit: never a file
  for (const OutputFrame& f : truth) held.push_back(f);
  EXPECT_FALSE(held.spilled());
  // The view of one member reads through the store.
  const PoseView poses(moved, &OutputFrame::joints);
  ASSERT_EQ(poses.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) ASSERT_EQ(std::memcmp(poses[i].data(), truth[i].joints.data(), sizeof(Pose)), 0);
  EXPECT_EQ(dance_frame_store(0, 30).limits().resident_blocks, 4u);
  EXPECT_EQ(dance_frame_store(1200, 30).limits().resident_blocks * 256, 36096u);
}

// The repeat fraction scans every earlier frame's descriptor: with them in a file, three blocks
// of 16 in memory, it is the held figure exactly, on the demo clips one after another (which
// repeat) and on one clip alone.
// The operations the dance's per-frame curves use in place of a vector's, on a store whose records
// are mostly in its file: each gives what the vector gives.
TEST(FrameStore, ACurveInAFileReadsAndResizesAsAVector) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> truth(1000);
  for (float& v : truth) v = u(rng);
  BlockStore<float> curve(BlockLimits{16, 3}, "a curve");
  curve.assign(truth);
  ASSERT_TRUE(curve.spilled());
  EXPECT_EQ(curve.limits().block_records, 16u) << "assign keeps the store's limits";
  EXPECT_EQ(curve.to_vector(), truth);
  EXPECT_EQ(std::vector<float>(curve.begin(), curve.end()), truth);
  EXPECT_EQ(curve.end() - curve.begin(), 1000);
  EXPECT_EQ(*std::max_element(curve.begin(), curve.end()), *std::max_element(truth.begin(), truth.end()));
  EXPECT_EQ(curve.front(), truth.front());
  EXPECT_EQ(curve.back(), truth.back());
  double sum = 0, want = 0;
  for (float v : curve) sum += v;
  for (float v : truth) want += v;
  EXPECT_EQ(sum, want);
  const StridedView<float> view(curve);
  ASSERT_EQ(view.size(), truth.size());
  for (size_t i = truth.size(); i-- > 0;) ASSERT_EQ(view[i], truth[i]) << i;
  BlockStore<float> copy = curve;
  EXPECT_TRUE(copy == curve);
  copy[500] += 1;
  EXPECT_FALSE(copy == curve);
  copy.resize(400);
  truth.resize(400);
  EXPECT_EQ(copy.to_vector(), truth) << "shrinking keeps the first records";
  copy.resize(700);
  truth.resize(700);
  EXPECT_EQ(copy.to_vector(), truth) << "growing adds zeros, also over records forgotten by a shrink";
  EXPECT_FALSE(copy == curve);
}

TEST(FrameStore, TheFiguresWithTheirPerFrameArraysInAFileAreTheHeldOnes) {
  std::vector<Pose> poses;
  for (auto& c : assets::make_demo_motion_library()) {
    const MotionClip clip = make_motion_clip(c.bvh, c.name, 0, MotionParams{});
    poses.insert(poses.end(), clip.poses.begin(), clip.poses.end());
    if (poses.size() > 600) break;
  }
  ASSERT_GT(poses.size(), 200u);
  FigureParams spilled;
  spilled.frame_limits = BlockLimits{16, 3};
  for (size_t n : {poses.size(), size_t{200}}) {
    const std::vector<Pose> part(poses.begin(), poses.begin() + static_cast<std::ptrdiff_t>(n));
    const MotionFigures held = motion_figures(part, 30);
    const MotionFigures file = motion_figures(part, 30, 0, spilled);
    EXPECT_GT(held.repeat_fraction, 0.0) << n;
    EXPECT_EQ(held.repeat_fraction, file.repeat_fraction) << n;
    // The other figures from their per-frame arrays in the store's limits (speed, smoothing).
    EXPECT_TRUE(file.speed.spilled()) << n;
    EXPECT_EQ(held.speed, file.speed) << n;
    EXPECT_EQ(held.kinematic_beats_s, file.kinematic_beats_s) << n;
    EXPECT_EQ(held.energy, file.energy) << n;
    EXPECT_EQ(held.still_fraction, file.still_fraction) << n;
    EXPECT_EQ(held.foot_slide, file.foot_slide) << n;
    EXPECT_EQ(held.foot_sink, file.foot_sink) << n;
    EXPECT_EQ(held.root_speed_p999, file.root_speed_p999) << n;
    EXPECT_EQ(held.ankle_accel_p999, file.ankle_accel_p999) << n;
    EXPECT_EQ(held.pfc, file.pfc) << n;
  }
}

// In a child process: `body` must throw an output error whose message holds `expect`.
void expect_output_error_in_child(const std::function<void()>& body, const std::string& expect) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      body();
    } catch (const Error& e) {
      _exit(e.kind() == ErrorKind::Output && std::string(e.what()).find(expect) != std::string::npos ? 0 : 2);
    } catch (...) {
      _exit(3);
    }
    _exit(4);  // nothing thrown
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "expected an output error naming \"" << expect << "\" (2: another message, 3: another error, 4: none)";
}

TEST(FrameStore, AFullDiskOrNoTemporaryFolderIsAnOutputError) {
  auto fill = [] {
    std::mt19937 rng(1);
    FrameStore store(BlockLimits{8, 3}, "the dance's frames");
    for (int i = 0; i < 400; ++i) store.push_back(random_frame(rng));
  };
  expect_output_error_in_child(
      [&] {
        std::signal(SIGXFSZ, SIG_IGN);  // a full disk: writes past the limit fail with EFBIG
        rlimit r{16384, 16384};
        setrlimit(RLIMIT_FSIZE, &r);
        fill();
      },
      "writing the dance's frames to a temporary file failed");
  expect_output_error_in_child(
      [&] {
        setenv("TMPDIR", "/nonexistent-dancegraph-folder", 1);
        fill();
      },
      "/nonexistent-dancegraph-folder: cannot make a temporary file for the dance's frames");
}

// A 45-second dance (1350 frames) through the whole pipeline, its frames held, and again with
// 4 blocks of 256 in memory and the rest in the file: the same BVH, video and report. The video
// past the bound is written in fragments (its muxer's index is not held either): the same frames.
TEST(FrameStore, ADanceWhoseFramesGoToTheFileGivesTheSameOutputs) {
  const std::string dir = test::temp_dir("frame_store");
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  const MotionGraph graph = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  write_wav(dir + "/song.wav", test::chord_song(120, 4, 23, 22050, nullptr, nullptr), 22050, 1);
  size_t res_frames = 0;
  auto run = [&](double hold_s, const std::string& name, bool& spilled) {
    DanceRequest req;
    req.graph = graph;
    req.song_path = req.audio_track_path = dir + "/song.wav";
    req.quiet = true;
    req.report_timing = false;
    req.synth.hold_frames_s = hold_s;
    req.render.width = 160, req.render.height = 90;
    req.out.mp4 = dir + "/" + name + ".mp4";
    req.out.bvh = dir + "/" + name + ".bvh";
    req.out.report = dir + "/" + name + ".json";
    DanceResult res = run_dance(req, *cpu);
    EXPECT_GT(res.frames.size(), 1300u);
    res_frames = res.frames.size();
    spilled = res.frames.spilled();
    // The per-frame curves from synthesis to the report (and the song's) keep the frames' limits.
    const Choreography& ch = res.choreo;
    for (const FrameCurve* curve : {&ch.asc_beat, &ch.asc_intensity, &ch.mc_stop, &ch.mc_intensity, &ch.energy_target,
                                    &ch.mc_intensity_scaled})
      EXPECT_EQ(curve->spilled(), spilled) << name;
    EXPECT_EQ(ch.items.spilled(), spilled) << name;
    EXPECT_EQ(res.snap.source.spilled(), spilled) << name;
    for (int foot = 0; foot < 2; ++foot) {
      EXPECT_EQ(res.contacts[foot].spilled(), spilled) << name;
      EXPECT_EQ(res.footplant.planted[foot].spilled(), spilled) << name;
    }
    EXPECT_EQ(res.quality.figures.speed.spilled(), spilled) << name;
  };
  bool held_spilled = true, file_spilled = false;
  run(1200, "held", held_spilled);
  run(0, "file", file_spilled);
  EXPECT_FALSE(held_spilled);
  ASSERT_TRUE(file_spilled);
  EXPECT_EQ(file_bytes(dir + "/held.bvh"), file_bytes(dir + "/file.bvh"));
  const std::string held_mp4 = file_bytes(dir + "/held.mp4"), file_mp4 = file_bytes(dir + "/file.mp4");
  EXPECT_EQ(held_mp4.find("moof"), std::string::npos) << "a dance within the bound is written with faststart";
  EXPECT_LT(held_mp4.find("moov"), held_mp4.find("mdat"));
  EXPECT_NE(file_mp4.find("moof"), std::string::npos) << "a dance past the bound is written in fragments";
  const auto held_frames = test::decoded_frame_hashes(dir + "/held.mp4");
  EXPECT_EQ(held_frames.size(), res_frames);
  EXPECT_EQ(held_frames, test::decoded_frame_hashes(dir + "/file.mp4"));
  nlohmann::json held = nlohmann::json::parse(file_bytes(dir + "/held.json"));
  nlohmann::json file = nlohmann::json::parse(file_bytes(dir + "/file.json"));
  EXPECT_EQ(held["parameters"]["synthesis"]["hold-frames-s"]["value"], 1200);
  held["parameters"]["synthesis"].erase("hold-frames-s");
  file["parameters"]["synthesis"].erase("hold-frames-s");
  EXPECT_EQ(held, file);
}

}  // namespace
}  // namespace dg
