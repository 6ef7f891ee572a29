// Synthesis: length, determinism, quality against baselines on real data, BVH output, backend
// agreement, and the awkward inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <filesystem>
#include <fstream>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/util/error.h"
#include "host/graph/graph_file.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "host/synth/bvh_export.h"
#include "host/synth/quality.h"
#include "host/synth/pose_sequence.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

MotionGraph demo_graph(compute::Backend& b) {
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  return build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, b);
}

MusicFeatures demo_music(compute::Backend& b) {
  auto song = assets::make_demo_song();
  const std::string wav = test::temp_dir("synth-song") + "/demo.wav";
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  return analyze_music_file(wav, MusicParams{}, b);
}

TEST(Synth, LastsExactlyAsLongAsTheSongAndIsDeterministic) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  MusicFeatures m = demo_music(*cpu);
  SynthParams p;
  Choreography a = synthesize(g, m, p, *cpu), b = synthesize(g, m, p, *cpu);
  EXPECT_EQ(a.items.size(), static_cast<size_t>(std::llround(m.duration * 30)));
  ASSERT_EQ(a.items.size(), b.items.size());
  for (size_t i = 0; i < a.items.size(); ++i) {
    EXPECT_EQ(a.items[i].frame, b.items[i].frame);
    EXPECT_EQ(a.items[i].transition, b.items[i].transition);
  }
  const std::string ba = format_bvh(retarget_to_bvh(g.library.clips[0], pose_sequence(g, a), 30));
  const std::string bb = format_bvh(retarget_to_bvh(g.library.clips[0], pose_sequence(g, b), 30));
  EXPECT_EQ(ba, bb);
  p.seed = 7;
  Choreography c = synthesize(g, m, p, *cpu);
  bool differ = false;
  for (size_t i = 0; i < c.items.size(); ++i) differ |= c.items[i].frame != a.items[i].frame;
  EXPECT_TRUE(differ);
}

// The replay memory: with it, no library frame plays twice within the reuse window (the demo's
// graph always leaves another way); without it, the search replays the best-scoring motion.
TEST(Synth, TheReplayPenaltyKeepsTheDanceFromReplayingItself) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  MusicFeatures m = demo_music(*cpu);
  auto replays_within = [](const Choreography& ch, int64_t frames) {
    std::map<int64_t, int64_t> last;
    int replays = 0;
    for (int64_t i = 0; i < static_cast<int64_t>(ch.items.size()); ++i) {
      const int64_t f = ch.items[i].frame;
      if (f < 0) continue;
      auto it = last.find(f);
      replays += it != last.end() && i - it->second < frames;
      last[f] = i;
    }
    return replays;
  };
  SynthParams with;
  const Choreography a = synthesize(g, m, with, *cpu);
  EXPECT_EQ(replays_within(a, 300), 0);
  SynthParams without;
  without.reuse_window = 0;
  without.reuse_weight = 0;
  const Choreography b = synthesize(g, m, without, *cpu);
  EXPECT_GT(replays_within(b, 300), 30) << "the test needs a dance that replays without the memory";
}

TEST(Synth, PosesAreContinuousAcrossTransitions) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  Choreography ch = synthesize(g, demo_music(*cpu), SynthParams{}, *cpu);
  auto frames = pose_sequence(g, ch);
  // Transitions are built so that no link turns faster (in the body frame) than the data's
  // maximum; across every output frame, clip or transition, no link turns faster than it ever
  // does in the library, and the root moves no faster than it ever does there (with a margin
  // for the transition's root interpolation).
  std::array<double, kLinks> fastest{};
  double root_fastest = 0;
  auto angle = [](const glm::dvec3& a, const glm::dvec3& b) { return std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)); };
  for (auto& c : g.library.clips)
    for (size_t f = 1; f < c.size(); ++f) {
      for (int l = 0; l < kLinks; ++l) fastest[l] = std::max(fastest[l], angle(c.links[f][l], c.links[f - 1][l]));
      root_fastest = std::max(root_fastest, glm::length(c.frames[f].t - c.frames[f - 1].t));
    }
  for (size_t i = 1; i < frames.size(); ++i) {
    for (int l = 0; l < kLinks; ++l)
      ASSERT_LE(angle(frames[i].links[l], frames[i - 1].links[l]), fastest[l] * 1.01 + 1e-9) << "frame " << i << " link " << l;
    ASSERT_LE(glm::length(frames[i].body.t - frames[i - 1].body.t), 1.25 * root_fastest + 0.01) << "frame " << i;
  }
}

TEST(Synth, BvhOutputReproducesTheBodyModelPose) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  Choreography ch = synthesize(g, demo_music(*cpu), SynthParams{}, *cpu);
  auto frames = pose_sequence(g, ch);
  BvhClip out = retarget_to_bvh(g.library.clips[0], frames, 30);
  EXPECT_NEAR(out.frame_time, 1.0 / 30, 1e-12);
  EXPECT_EQ(out.frames, static_cast<int64_t>(frames.size()));
  // Reload the written text and compare forward kinematics with the targets.
  BvhClip back = parse_bvh(format_bvh(out), "dance.bvh");
  const SkeletonMapping& m = g.library.clips[0].mapping;
  std::vector<glm::dmat4> w;
  double worst = 0;
  for (int64_t f = 0; f < back.frames; f += 7) {
    forward_kinematics(back, f, w);
    for (int k : {kHips, kHead, kLElbow, kRElbow, kLWrist, kRWrist, kLKnee, kRKnee, kLAnkle, kRAnkle})
      worst = std::max(worst, glm::length(to_world(m, glm::dvec3(w[m.joint[k]][3])) - frames[f].joints[k]));
  }
  EXPECT_LT(worst, 0.03);  // metres
}

TEST(Synth, ShortSongsSilenceAndSmallGraphsWarnButWork) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  {
    std::vector<double> t = {0.2, 0.7, 1.2, 1.7, 2.2};
    MusicFeatures m = analyze_music(test::click_track(t, 2.5, 22050), MusicParams{}, *cpu, "short");
    Choreography ch = synthesize(g, m, SynthParams{}, *cpu);
    EXPECT_EQ(ch.items.size(), 75u);
    ASSERT_FALSE(ch.warnings.empty());
    EXPECT_NE(ch.warnings[0].find("shorter than the window"), std::string::npos);
  }
  {
    MusicFeatures m = analyze_music(std::vector<float>(22050 * 8, 0.0f), MusicParams{}, *cpu, "silence");
    Choreography ch = synthesize(g, m, SynthParams{}, *cpu);
    EXPECT_EQ(ch.items.size(), 240u);
    bool said = false;
    for (auto& w : ch.warnings) said |= w.find("no beats") != std::string::npos;
    EXPECT_TRUE(said);
  }
  {
    // Three minutes of music on 51 s of motion: it loops, with a warning.
    std::vector<double> t;
    for (double x = 0.3; x < 180; x += 0.5) t.push_back(x);
    MusicFeatures m = analyze_music(test::click_track(t, 180, 22050), MusicParams{}, *cpu, "long");
    Choreography ch = synthesize(g, m, SynthParams{}, *cpu);
    EXPECT_EQ(ch.items.size(), 5400u);
    bool said = false;
    for (auto& w : ch.warnings) said |= w.find("loops") != std::string::npos;
    EXPECT_TRUE(said);
  }
}

// Backend agreement end to end, on real data when present (the demo otherwise): the same song
// and library on the CPU and on Vulkan choose the same segments, unless two candidates' scores
// tie within the kernels' tolerance (1e-5 of the summed terms), which the step records show.
TEST(conformance, DanceCpuVsVulkanChooseTheSameSegments) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  auto cpu = compute::make_cpu_backend();
  const std::string data = test::data_dir();
  MotionGraph g;
  MusicFeatures m, mv;
  if (!data.empty()) {
    MotionLibrary lib;
    for (const char* f : {"005_02.bvh", "005_04.bvh", "005_07.bvh", "005_12.bvh"})
      lib.clips.push_back(load_motion_clip(data + "/bvh/cmu_05_dance_cc/" + f, MotionParams{}));
    g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *vkb);
    const std::string song = data + "/audio_beats/gtzan/country.00001.wav";
    m = analyze_music_file(song, MusicParams{}, *cpu);
    mv = analyze_music_file(song, MusicParams{}, *vkb);
  } else {
    if (test::in_ci()) FAIL() << "CI=true but ../shared/data is missing";
    g = demo_graph(*cpu);
    m = demo_music(*cpu);
    mv = demo_music(*vkb);
  }
  ASSERT_EQ(m.beats.size(), mv.beats.size());
  for (size_t i = 0; i < m.beats.size(); ++i) EXPECT_NEAR(m.beats[i], mv.beats[i], 1e-3);
  SynthParams p;
  Choreography a = synthesize(g, m, p, *cpu), b = synthesize(g, m, p, *vkb);
  ASSERT_EQ(a.items.size(), b.items.size());
  size_t first_diff = a.items.size();
  for (size_t i = 0; i < a.items.size(); ++i)
    if (a.items[i].frame != b.items[i].frame || a.items[i].transition != b.items[i].transition) {
      first_diff = i;
      break;
    }
  if (first_diff < a.items.size()) {
    // The step that chose differently must show a tie of its candidates' scores.
    size_t s = 0;
    while (s + 1 < a.steps.size() && a.steps[s + 1].out_frame <= static_cast<int64_t>(first_diff)) ++s;
    EXPECT_NEAR(a.steps[s].chosen_beat, b.steps[s].chosen_beat, 1e-5 * (1 + std::abs(a.steps[s].chosen_beat)))
        << "the backends first differ at frame " << first_diff << " without a tie";
  }
}

// Quality on real data: the cmu_05_dance_cc library and annotated songs.
TEST(Synth, BeatsAndIntensityBeatTheBaselinesOnRealData) {
  DG_REQUIRE_DATA(data);
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& f : find_bvh_files({data + "/bvh/cmu_05_dance_cc"})) lib.clips.push_back(load_motion_clip(f, MotionParams{}));
  MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  double hit = 0, hit_rw = 0, hit_shift = 0, bas = 0, bas_rw = 0, bas_shift = 0, corr = 0, corr_rhythm = 0;
  int n = 0;
  for (const char* song : {"gtzan/pop.00001", "gtzan/country.00001", "gtzan/hiphop.00002", "gtzan/metal.00002",
                           "ballroom/Media-105901"}) {
    const std::string wav = data + "/audio_beats/" + song + ".wav";
    MusicFeatures m = analyze_music_file(wav, MusicParams{}, *cpu);
    std::vector<double> ref, shifted;
    std::ifstream in(data + "/audio_beats/" + song + ".beats");
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#' && std::stod(line) <= m.duration) ref.push_back(std::stod(line));
    for (size_t i = 0; i + 1 < ref.size(); ++i) shifted.push_back(0.5 * (ref[i] + ref[i + 1]));  // off the beat
    SynthParams p;
    auto run = [&](const SynthParams& sp) {
      Choreography ch = synthesize(g, m, sp, *cpu);
      return std::make_pair(pose_sequence(g, ch), ch);
    };
    auto [frames, ch] = run(p);
    DanceQuality q = evaluate_dance(frames, 30, ref, ch.asc_intensity);
    DanceQuality qs = evaluate_dance(frames, 30, shifted, ch.asc_intensity);
    SynthParams rw = p;
    rw.random_walk = true;
    auto [frames_rw, ch_rw] = run(rw);
    DanceQuality qr = evaluate_dance(frames_rw, 30, ref, ch_rw.asc_intensity);
    SynthParams ro = p;
    ro.rhythm_only = true;
    auto [frames_ro, ch_ro] = run(ro);
    DanceQuality qo = evaluate_dance(frames_ro, 30, ref, ch_ro.asc_intensity);
    hit += q.beat_hit_fraction, hit_rw += qr.beat_hit_fraction, hit_shift += qs.beat_hit_fraction;
    bas += q.beat_alignment, bas_rw += qr.beat_alignment, bas_shift += qs.beat_alignment;
    corr += q.intensity_correlation, corr_rhythm += qo.intensity_correlation;
    ++n;
  }
  hit /= n, hit_rw /= n, hit_shift /= n, bas /= n, bas_rw /= n, bas_shift /= n, corr /= n, corr_rhythm /= n;
  std::cout << "beats with a keyframe within 50 ms: " << hit << " (random walk " << hit_rw << ", shifted beats " << hit_shift
            << ")\nbeat alignment score: " << bas << " (random walk " << bas_rw << ", shifted beats " << bas_shift
            << ")\nintensity correlation: " << corr << " (rhythm only " << corr_rhythm << ")\n";
  EXPECT_GT(hit, hit_rw + 0.1);
  EXPECT_GT(hit, hit_shift + 0.1);
  EXPECT_GT(bas, bas_rw + 0.05);
  EXPECT_GT(bas, bas_shift + 0.05);
  EXPECT_GT(corr, corr_rhythm);
}

}  // namespace
}  // namespace dg
