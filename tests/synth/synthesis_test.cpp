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
#include "host/motion/figures.h"
#include "host/music/analysis.h"
#include "host/pipeline/dance_pipeline.h"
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
  // Replays within `frames`, leaving out the steps where every path replayed (the graph left no
  // other way) unless `all`.
  auto replays_within = [](const Choreography& ch, int64_t frames, bool all) {
    std::vector<uint8_t> forced(ch.items.size(), 0);
    for (const SynthStep& s : ch.steps)
      if (s.every_path_replays)
        for (int64_t i = s.out_frame; i < s.out_frame + s.committed && i < static_cast<int64_t>(forced.size()); ++i) forced[i] = 1;
    std::map<int64_t, int64_t> last;
    int replays = 0;
    for (int64_t i = 0; i < static_cast<int64_t>(ch.items.size()); ++i) {
      const int64_t f = ch.items[i].frame;
      if (f < 0) continue;
      auto it = last.find(f);
      replays += it != last.end() && i - it->second < frames && (all || !forced[i]);
      last[f] = i;
    }
    return replays;
  };
  SynthParams with;
  int forced_steps = 0;
  for (int seed : {1, 2, 3}) {
    with.seed = seed;
    const Choreography a = synthesize(g, m, with, *cpu);
    EXPECT_EQ(replays_within(a, 300, false), 0) << "seed " << seed;
    for (const SynthStep& s : a.steps) forced_steps += s.every_path_replays;
  }
  EXPECT_LE(forced_steps, 3) << "the demo's graph almost always leaves a fresh way";
  with.seed = 1;
  SynthParams without;
  without.reuse_window = 0;
  without.reuse_weight = 0;
  const Choreography b = synthesize(g, m, without, *cpu);
  EXPECT_GT(replays_within(b, 300, true), 30) << "the test needs a dance that replays without the memory";
}

// A toy graph of two 4-s loops whose ends lead to either start (transitions of 6 frames): a
// still loop (no intensity) and a moving one. Both have the same hand stops, every 0.5 s, so the
// beat score cannot tell them apart: only the mood can.
MotionGraph still_and_moving_loops() {
  MotionGraph g;
  constexpr int n = 120;
  for (int c = 0; c < 2; ++c) {
    MotionClip clip;
    clip.name = c == 0 ? "still" : "moving";
    clip.poses.resize(n);
    clip.mc_stop.resize(n);
    clip.mc_intensity.assign(n, c == 0 ? 0.0 : 2.0);
    for (int f = 0; f < n; ++f) clip.mc_stop[f] = std::exp(-std::pow((f % 15) - 7, 2) / 4.0);
    g.library.clips.push_back(std::move(clip));
  }
  g.library.index();
  for (uint32_t from : {n - 1, 2 * n - 1})
    for (uint32_t to : {0, n}) g.transitions.push_back({from, to, 6, 1.0f});
  prune_to_component(g);
  return g;
}

MusicFeatures steady_song(double integrated_lufs, double onsets_per_s) {
  MusicFeatures m;
  m.duration = 20;
  for (double t = 0.5; t < m.duration; t += 0.5) m.beats.push_back(t), m.asc_beat.push_back(1.0);
  m.loudness.integrated_lufs = integrated_lufs;
  m.onset_density = onsets_per_s;
  return m;
}

// After the first 5 s: the start frame is the seed's, and may lie in either loop.
double fraction_in_clip(const MotionGraph& g, const Choreography& ch, int clip) {
  int in = 0, frames = 0;
  for (size_t i = 150; i < ch.items.size(); ++i)
    if (ch.items[i].frame >= 0) ++frames, in += g.library.locate(ch.items[i].frame).first == clip;
  return double(in) / std::max(1, frames);
}

TEST(Synth, ALoudSongPicksTheMovingLoopAndAQuietOneTheStillLoop) {
  auto cpu = compute::make_cpu_backend();
  const MotionGraph g = still_and_moving_loops();
  for (int seed : {1, 2, 3}) {
    SynthParams p;
    p.seed = seed;
    p.reuse_window = p.reuse_weight = 0;  // two loops cannot help replaying: the mood decides here
    const Choreography loud = synthesize(g, steady_song(-9, 8), p, *cpu);
    EXPECT_GT(fraction_in_clip(g, loud, 1), 0.95) << "seed " << seed << ", mood " << loud.mood;
    const Choreography quiet = synthesize(g, steady_song(-35, 1), p, *cpu);
    EXPECT_GT(fraction_in_clip(g, quiet, 0), 0.95) << "seed " << seed << ", mood " << quiet.mood;
    // Rhythm only, the beat scores tie and the loud song no longer keeps to the moving loop.
    SynthParams ro = p;
    ro.rhythm_only = true;
    const double moving = fraction_in_clip(g, synthesize(g, steady_song(-9, 8), ro, *cpu), 1);
    std::cout << "seed " << seed << ", rhythm only: " << moving << " of the frames in the moving loop\n";
    EXPECT_LT(moving, 0.95) << "seed " << seed;
  }
}

// A passage one standard deviation louder than the song's mean asks for passage-gain more of
// the library's energy percentile. The deviation is the smoothed loudness's: here a 6 dB step
// between the halves under a 4 Hz ripple of +-6 dB (a beat's), which the smoothing removes and
// which, counted in the deviation, made the halves' targets differ by about half what was asked.
TEST(Synth, ALouderPassageAsksForPassageGainMorePerStandardDeviation) {
  auto cpu = compute::make_cpu_backend();
  const MotionGraph g = still_and_moving_loops();
  MusicFeatures m = steady_song(-20, 5);  // mood 0.5: the targets stay inside the clamp
  for (int i = 0; i < 200; ++i) {
    const double t = (i + 1) / m.loudness.momentary_rate;
    m.loudness.momentary_lufs.push_back(static_cast<float>((t < 10 ? -23 : -17) + 6 * std::sin(2 * M_PI * 4 * t)));
  }
  SynthParams p;
  const Choreography ch = synthesize(g, m, p, *cpu);
  auto mean_target = [&](double from, double to) {
    double sum = 0;
    int n = 0;
    for (int i = static_cast<int>(from * ch.fps); i < static_cast<int>(to * ch.fps); ++i) sum += ch.energy_target[i], ++n;
    return sum / n;
  };
  // Each half a standard deviation from the mean: 2 x passage-gain apart in percentile, twice
  // that on Eq. 12's scale [-1, 1].
  const double apart = mean_target(12, 18) - mean_target(2, 8);
  EXPECT_NEAR(apart, 4 * p.passage_gain, 0.1 * 4 * p.passage_gain);
}

// Two loops alike in hand stops and intensity, but the feet of the first skate on the floor 1 h/s
// (MotionClip::foot_skate): among BP the dance keeps to the second, where the cleanup can hold
// its feet; without the skate term nothing tells them apart.
TEST(Synth, AmongEqualPathsTheOneWhoseFeetDoNotSkateIsChosen) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = still_and_moving_loops();
  for (int c = 0; c < 2; ++c) {
    MotionClip& clip = g.library.clips[c];
    clip.mc_intensity.assign(clip.size(), 2.0);
    clip.foot_skate.assign(clip.size(), c == 0 ? 1.0 : 0.0);
  }
  for (int seed : {1, 2, 3}) {
    SynthParams p;
    p.seed = seed;
    p.reuse_window = p.reuse_weight = 0;  // two loops cannot help replaying
    const Choreography ch = synthesize(g, steady_song(-9, 8), p, *cpu);
    EXPECT_GT(fraction_in_clip(g, ch, 1), 0.95) << "seed " << seed;
    SynthParams off = p;
    off.skate_weight = 0;
    const double skating = fraction_in_clip(g, synthesize(g, steady_song(-9, 8), off, *cpu), 0);
    std::cout << "seed " << seed << ", no skate term: " << skating << " of the frames in the skating loop\n";
    EXPECT_GT(skating, 0.05) << "seed " << seed << ": the loops must tie without the skate term";
  }
}

// The demo song's second part is about 10 dB louder than its first: the dance moves more there.
TEST(Synth, TheDemoDancesHarderInItsLoudHalf) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  MusicFeatures m = demo_music(*cpu);
  const double split = assets::make_demo_song().quiet_until;
  auto halves = [&](const SynthParams& p) {
    const Choreography ch = synthesize(g, m, p, *cpu);
    const MotionFigures f = motion_figures(joint_positions(pose_sequence(g, ch)), 30, g.library.clips[0].body_height);
    double quiet = 0, loud = 0;
    int nq = 0, nl = 0;
    for (size_t i = 0; i < f.speed.size(); ++i) (i / 30.0 < split ? (quiet += f.speed[i], ++nq) : (loud += f.speed[i], ++nl));
    return std::make_pair(quiet / std::max(1, nq), loud / std::max(1, nl));
  };
  for (int seed : {1, 2, 3}) {
    SynthParams p;
    p.seed = seed;
    const auto [quiet, loud] = halves(p);
    std::cout << "demo, seed " << seed << ": quiet part " << quiet << " h/s, loud part " << loud << " h/s\n";
    EXPECT_GE(loud, 1.4 * quiet) << "seed " << seed;
  }
}

TEST(Synth, PosesAreContinuousAcrossTransitions) {
  auto cpu = compute::make_cpu_backend();
  MotionGraph g = demo_graph(*cpu);
  Choreography ch = synthesize(g, demo_music(*cpu), SynthParams{}, *cpu);
  auto frames = posed_sequence(g, ch);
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
    ASSERT_LE(glm::length(frames[i].pose.body.t - frames[i - 1].pose.body.t), 1.25 * root_fastest + 0.01) << "frame " << i;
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
  // Streamed frame by frame (as dance writes a BVH alone), the file is the same, byte for byte,
  // as the held dance written beside a glTF.
  const std::string dir = test::temp_dir("bvh-stream");
  write_dance_bvh(dir + "/held.bvh", out);
  write_retargeted_bvh(dir + "/streamed.bvh", g.library.clips[0], frames, 30);
  std::ifstream a(dir + "/held.bvh"), b(dir + "/streamed.bvh");
  const std::string ta((std::istreambuf_iterator<char>(a)), {}), tb((std::istreambuf_iterator<char>(b)), {});
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_TRUE(ta == tb);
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
  MotionLibrary lib;  // issue 13's library: the 15 clips 005_*.bvh
  for (auto& f : find_bvh_files({data + "/bvh/cmu_05_dance_cc"}))
    if (std::filesystem::path(f).filename().string().rfind("005_", 0) == 0) lib.clips.push_back(load_motion_clip(f, MotionParams{}));
  ASSERT_EQ(lib.clips.size(), 15u);
  MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  double hit = 0, hit_rw = 0, hit_shift = 0, bas = 0, bas_rw = 0, bas_shift = 0, corr = 0, corr_rhythm = 0;
  double gain = 0, gain_rw = 0, bas_sig = 0, bas_sig_rw = 0;
  std::vector<double> loudness, energy;
  int n = 0;
  // country.00000, the loudest, asks for the library's liveliest motion all along: the hardest
  // for the repeat fraction (0.33 here when the liveliest mood targeted the 90th energy percentile
  // and beat snapping reached 0.15 s; 0.21 now).
  for (const char* song : {"gtzan/pop.00001", "gtzan/country.00001", "gtzan/hiphop.00002", "gtzan/metal.00002",
                           "ballroom/Media-105901", "gtzan/classical.00001", "gtzan/jazz.00001", "gtzan/country.00000"}) {
    const std::string wav = data + "/audio_beats/" + song + ".wav";
    MusicFeatures m = analyze_music_file(wav, MusicParams{}, *cpu);
    std::vector<double> ref, shifted;
    std::ifstream in(data + "/audio_beats/" + song + ".beats");
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#' && std::stod(line) <= m.duration) ref.push_back(std::stod(line));
    for (size_t i = 0; i + 1 < ref.size(); ++i) shifted.push_back(0.5 * (ref[i] + ref[i + 1]));  // off the beat
    SynthParams p;
    // Each dance as the program puts it out (hand stops snapped to the beats, feet cleaned, on the
    // library's skeleton): the figures are the output's, as issue 13 measures them.
    auto run = [&](const SynthParams& sp) {
      DanceRequest req;
      req.graph = g;
      req.song_path = wav;
      req.synth = sp;
      req.quiet = true;
      DanceResult res = run_dance(req, *cpu);
      return std::make_pair(std::move(res.frames), std::move(res.choreo));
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
    // The viewer's figures, from the joint positions (issue 13's targets).
    EXPECT_LE(q.figures.still_fraction, 0.35) << song;
    EXPECT_LE(q.figures.repeat_fraction, 0.30) << song;
    gain += q.beat_alignment_significant - q.beat_alignment_shifted;
    gain_rw += qr.beat_alignment_significant - qr.beat_alignment_shifted;
    bas_sig += q.beat_alignment_significant, bas_sig_rw += qr.beat_alignment_significant;
    loudness.push_back(m.loudness.integrated_lufs);
    energy.push_back(q.figures.energy);
    hit += q.beat_hit_fraction, hit_rw += qr.beat_hit_fraction, hit_shift += qs.beat_hit_fraction;
    bas += q.beat_alignment, bas_rw += qr.beat_alignment, bas_shift += qs.beat_alignment;
    corr += q.intensity_correlation, corr_rhythm += qo.intensity_correlation;
    ++n;
  }
  hit /= n, hit_rw /= n, hit_shift /= n, bas /= n, bas_rw /= n, bas_shift /= n, corr /= n, corr_rhythm /= n;
  gain /= n, gain_rw /= n, bas_sig /= n, bas_sig_rw /= n;
  auto ranks = [](const std::vector<double>& v) {
    std::vector<double> r(v.size());
    for (size_t i = 0; i < v.size(); ++i)
      for (size_t j = 0; j < v.size(); ++j) r[i] += v[j] < v[i];
    return r;
  };
  const std::vector<double> rl = ranks(loudness), re = ranks(energy);
  double d2 = 0;
  for (size_t i = 0; i < rl.size(); ++i) d2 += (rl[i] - re[i]) * (rl[i] - re[i]);
  const double spearman = 1 - 6 * d2 / (n * (double(n) * n - 1));
  std::cout << "significant-beat alignment gain over shifted beats: " << gain << " (random walk " << gain_rw
            << ")\nsignificant-beat alignment: " << bas_sig << " (random walk " << bas_sig_rw << ")\nSpearman(integrated loudness, energy) over "
            << n << " songs: " << spearman << "\n";
  EXPECT_GT(gain, gain_rw + 0.05);
  EXPECT_GE(spearman, 0.5);
  // Issue 13's beat-alignment targets, on this subset of its songs (seed 1).
  EXPECT_GE(bas_sig, 0.30);
  EXPECT_GE(gain, 0.12);
  std::cout << "beats with a keyframe within 50 ms: " << hit << " (random walk " << hit_rw << ", shifted beats " << hit_shift
            << ")\nbeat alignment score: " << bas << " (random walk " << bas_rw << ", shifted beats " << bas_shift
            << ")\nintensity correlation: " << corr << " (rhythm only " << corr_rhythm << ")\n";
  EXPECT_GT(hit, hit_rw + 0.1);
  EXPECT_GT(hit, hit_shift + 0.1);
  // Against the random walk, which stands still most of the time on this library, the beat
  // alignment counts only significant kinematic beats: the older score takes every minimum of the
  // joint speed, and a standing figure's mocap noise has one every few frames (issue 13).
  EXPECT_GT(bas_sig, bas_sig_rw + 0.05);
  EXPECT_GT(bas, bas_shift + 0.05);
  EXPECT_GT(corr, corr_rhythm);
}

}  // namespace
}  // namespace dg
