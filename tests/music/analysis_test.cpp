// Music analysis: exact answers on synthetic songs, the demo song, MIDI renders, and accuracy on
// the annotated songs of the shared data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "assets/demo_song.h"
#include "host/util/error.h"
#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

constexpr auto& analyse = test::analyse_on_cpu;

using test::worst_miss;

class ClickTrack : public ::testing::TestWithParam<double> {};

TEST_P(ClickTrack, EveryBeatWithinTenMilliseconds) {
  const double bpm = GetParam();
  std::vector<double> truth;
  for (double t = 0.3; t < 20; t += 60.0 / bpm) truth.push_back(t);
  MusicFeatures mf = analyse(test::click_track(truth, 20.5, 22050));
  EXPECT_NEAR(mf.tempo_bpm, bpm, bpm * 0.02);
  ASSERT_GE(mf.beats.size(), truth.size() - 1);
  EXPECT_LE(worst_miss(truth, mf.beats, 0.5), 0.010);
  // And no beat without a click.
  EXPECT_LE(worst_miss(mf.beats, truth), 0.010);
}
INSTANTIATE_TEST_SUITE_P(Tempi, ClickTrack, ::testing::Values(72.0, 96.0, 120.0, 137.0));

// The tempo stage's levels as coconut_run2 (a MIDI render at 180 BPM) gave them: the product
// (comb x prior x sqrt objective) ranks 120 BPM first, its period 30 frames; the level 3:2 faster
// (180 BPM) has the larger comb and objective both, so it is kept. The half-tempo level has both
// larger too, and a slower 3:2 level may have: neither overrules the product.
TEST(Music, AFasterThreeToTwoLevelOverrulesThePriorOnlyOnBothEvidences) {
  const std::vector<TempoLevel> levels = {
      {30, 5.09, 3.06, 2.77}, {60, 2.10, 3.19, 3.30}, {45, 1.94, 1.39, 3.86}, {20, 3.88, 3.22, 3.00}};
  EXPECT_EQ(choose_tempo_level(levels), 3);
  auto without_faster_objective = levels;
  without_faster_objective[3].objective = 2.70;
  EXPECT_EQ(choose_tempo_level(without_faster_objective), 0);
  auto without_faster_comb = levels;
  without_faster_comb[3].comb = 3.00;
  EXPECT_EQ(choose_tempo_level(without_faster_comb), 0);
  auto slower_has_both = without_faster_comb;
  slower_has_both[2].comb = 3.50;
  EXPECT_EQ(choose_tempo_level(slower_has_both), 0);
  EXPECT_EQ(choose_tempo_level({}), -1);
}

// The levels as GTZAN reggae.00001 (annotated at 78 BPM) gave them, the period in frames: the
// product ranks the double tempo first (156.6 BPM, period 20); the half tempo's beats carry the
// snare on every other beat, t 21.4 and three times deep and more, so it is kept. Alternation only
// significant, or only deep, is no backbeat; neither is one at the faster octave or at a 3:2 level.
TEST(Music, ABackbeatAtHalfTheTempoTakesTheLevel) {
  const std::vector<TempoLevel> levels = {
      {20, 3.50, 2.28, 3.19, {1.31, 0.26}}, {40, 3.34, 2.43, 4.10, {21.4, 1.62}}, {30, 1.23, 0.91, 1.98, {3.74, 1.66}}};
  EXPECT_EQ(choose_tempo_level(levels), 1);
  auto shallow = levels;
  shallow[1].backbeat = {3.34, 0.30};  // as be_sharp's half tempo (the truth 109 BPM, the product's)
  EXPECT_EQ(choose_tempo_level(shallow), 0);
  auto not_significant = levels;
  not_significant[1].backbeat = {1.94, 1.40};
  EXPECT_EQ(choose_tempo_level(not_significant), 0);
  auto at_double = not_significant;
  at_double.push_back({10, 0.50, 0.40, 1.00, {9.0, 1.8}});
  EXPECT_EQ(choose_tempo_level(at_double), 0);
  // From the level kept: where the 3:2 faster one overrules the product, its own half tempo.
  auto from_faster = not_significant;
  from_faster.push_back({13.4, 3.0, 2.5, 3.3, {0.5, 0.1}});
  from_faster.push_back({26.6, 1.0, 1.0, 1.0, {5.0, 1.2}});
  EXPECT_EQ(choose_tempo_level(from_faster), 4);
  EXPECT_EQ(choose_tempo_level({levels[0], levels[2]}), 0);
}

TEST(Music, FollowsATempoRamp) {
  const auto truth = test::ramp_beats(100, 130, 0.4, 30);
  MusicFeatures mf = analyse(test::click_track(truth, 30, 22050));
  EXPECT_GE(test::beat_f_measure(truth, mf.beats), 0.95);
  EXPECT_LE(worst_miss(truth, mf.beats, 1.0), 0.02);
}

// A change of tempo, not a ramp: 24 s at 120 BPM, then 24 s at 144 (6:5), with softer sixteenths
// between the beats. Five sixteenths at 144 BPM (0.52 s) last about a beat at 120, so a period
// near the old one stays in the music after the change: the local tempo must move by the evidence,
// not stay by the prior. Both sections are followed, beat by beat, after the change's window.
TEST(Music, FollowsAStepChangeOfTempo) {
  std::vector<double> truth, sixteenths;
  for (double t = 0.4; t < 24.4 - 1e-9; t += 60.0 / 120) truth.push_back(t);
  for (double t = truth.back() + 60.0 / 144; t < 48.0; t += 60.0 / 144) truth.push_back(t);
  for (size_t i = 0; i + 1 < truth.size(); ++i)
    for (int k = 1; k < 4; ++k) sixteenths.push_back(truth[i] + k * (truth[i + 1] - truth[i]) / 4);
  std::vector<float> song = test::click_track(truth, 48.5, 22050);
  const std::vector<float> soft = test::click_track(sixteenths, 48.5, 22050);
  for (size_t i = 0; i < song.size(); ++i) song[i] += 0.25f * soft[i];
  MusicFeatures mf = analyse(song);
  std::vector<double> before, after;  // a tempo window (8 s) either side of the change left out
  for (double t : truth) (t < 20.4 ? before : after).push_back(t);
  after.erase(after.begin(), std::find_if(after.begin(), after.end(), [](double t) { return t > 28.4; }));
  EXPECT_GE(test::beat_f_measure(truth, mf.beats), 0.9);
  EXPECT_LE(worst_miss(before, mf.beats, 1.0), 0.02);
  EXPECT_LE(worst_miss(after, mf.beats), 0.02);
}

TEST(Music, FindsFourFourAndThreeFourFromChordChanges) {
  for (int meter : {4, 3}) {
    std::vector<double> beats, downbeats;
    auto x = test::chord_song(110, meter, 12, 22050, &beats, &downbeats);
    MusicFeatures mf = analyse(x);
    EXPECT_EQ(mf.meter, meter);
    EXPECT_GE(test::beat_f_measure(beats, mf.beats), 0.95) << meter;
    EXPECT_GE(test::beat_f_measure(downbeats, mf.downbeats), 0.9) << meter;
  }
}

TEST(Music, DemoSongBeatsWithinTwentyMillisecondsAndMeterFound) {
  const auto song = assets::make_demo_song();
  const std::string wav = test::temp_dir("demo-song") + "/demo.wav";
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  auto cpu = compute::make_cpu_backend();
  MusicFeatures mf = analyze_music_file(wav, MusicParams{}, *cpu);
  EXPECT_NEAR(mf.tempo_bpm, song.tempo_bpm, 1.0);
  EXPECT_EQ(mf.meter, song.meter);
  EXPECT_EQ(mf.beats.size(), song.beats.size());
  EXPECT_LE(worst_miss(song.beats, mf.beats), 0.020);
  EXPECT_LE(worst_miss(song.downbeats, mf.downbeats), 0.020);
  // The louder half is more intense.
  const auto grid = mf.intensity_on_grid(30, static_cast<size_t>(mf.duration * 30));
  double quiet = 0, loud = 0;
  int nq = 0, nl = 0;
  for (size_t i = 0; i < grid.size(); ++i) {
    const double t = i / 30.0;
    if (t > 1 && t < song.quiet_until - 1) quiet += grid[i], ++nq;
    if (t > song.quiet_until + 1 && t < song.beats.back()) loud += grid[i], ++nl;
  }
  EXPECT_GT(loud / nl, quiet / nq + 3.0);  // dB
}

TEST(Music, SilenceHasNoBeatsAndSaysSo) {
  MusicFeatures mf = analyse(std::vector<float>(22050 * 5, 0.0f));
  EXPECT_TRUE(mf.silent);
  EXPECT_TRUE(mf.beats.empty());
  ASSERT_FALSE(mf.warnings.empty());
  EXPECT_NE(mf.warnings[0].find("silent"), std::string::npos);
}

TEST(Music, TooShortIsAnInputError) {
  try {
    analyse(std::vector<float>(22050, 0.1f));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos);
  }
}

TEST(Music, CpuAndVulkanAgreeOnBeats) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  std::vector<double> beats;
  auto x = test::chord_song(120, 4, 6, 22050, &beats, nullptr);
  auto cpu = compute::make_cpu_backend();
  MusicFeatures a = analyze_music(x, MusicParams{}, *cpu, "t"), b = analyze_music(x, MusicParams{}, *vkb, "t");
  ASSERT_EQ(a.beats.size(), b.beats.size());
  for (size_t i = 0; i < a.beats.size(); ++i) EXPECT_NEAR(a.beats[i], b.beats[i], 1e-3);
  EXPECT_EQ(a.meter, b.meter);
}

// Audio decoding: formats, truncation, garbage.
// Rendered MIDI: beats from the tempo map (steady-tempo files start their first beat at 0).
TEST(Music, RenderedMidiFollowsTheTempoMap) {
  DG_REQUIRE_DATA(data);
  if (std::system("command -v fluidsynth > /dev/null") != 0 || !std::filesystem::exists("/usr/share/sounds/sf2/FluidR3_GM.sf2")) {
    if (test::in_ci()) FAIL() << "fluidsynth or its General MIDI soundfont is missing";
    GTEST_SKIP() << "fluidsynth not installed";
  }
  // same_level: the tempo must be found at the tempo map's level; otherwise (a human drum
  // performance, where half time is a fair hearing) the half or double level is allowed, and
  // every beat must still land on the tempo map's grid (the AMLt idea of MIR evaluation).
  struct Case { const char* file; double bpm; bool same_level; };
  const Case cases[] = {{"midi/openmsx/city_blues_redfarn.mid", 120, true},
                        {"midi/openmsx/mosey_along_redfarn.mid", 140, true},
                        {"midi/groove/1_funk-groove1_138_beat_4-4.mid", 138, false}};
  const std::string dir = test::temp_dir("midi");
  auto cpu = compute::make_cpu_backend();
  for (auto& c : cases) {
    const std::string wav = dir + "/" + std::filesystem::path(c.file).stem().string() + ".wav";
    const std::string cmd = "fluidsynth -ni -q /usr/share/sounds/sf2/FluidR3_GM.sf2 " + data + "/" + c.file + " -F " + wav +
                            " -r 22050 > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << c.file;
    // Analyse the first 25 s (the renders carry a long reverb tail).
    Audio a = decode_audio(wav, 22050, 1);
    a.samples.resize(std::min<size_t>(a.samples.size(), 22050 * 25));
    MusicFeatures mf = analyze_music(a.samples, MusicParams{}, *cpu, wav);
    std::vector<double> truth;
    for (double t = 0; t < 25; t += 60.0 / c.bpm) truth.push_back(t);
    if (c.same_level) {
      EXPECT_NEAR(mf.tempo_bpm, c.bpm, 0.03 * c.bpm) << c.file;
      EXPECT_GE(test::beat_f_measure(truth, mf.beats), 0.8) << c.file;
    } else {
      const double ratio = mf.tempo_bpm / c.bpm;
      EXPECT_TRUE(std::abs(ratio - 1) < 0.03 || std::abs(ratio - 0.5) < 0.015 || std::abs(ratio - 2) < 0.06) << mf.tempo_bpm;
      int on_grid = 0;
      for (double b : mf.beats) {
        double d = 1e9;
        for (double t : truth) d = std::min(d, std::abs(t - b));
        on_grid += d <= 0.07;
      }
      EXPECT_GE(on_grid, 0.9 * mf.beats.size()) << c.file;
    }
  }
}

// Accuracy on the annotated real songs (mir_eval's F-measure, +-70 ms).
TEST(Music, AnnotatedSongsBeatTheEssentiaPeer) {
  DG_REQUIRE_DATA(data);
  namespace fs = std::filesystem;
  auto cpu = compute::make_cpu_backend();
  double sum = 0;
  int n = 0;
  for (auto& e : fs::recursive_directory_iterator(data + "/audio_beats")) {
    if (e.path().extension() != ".beats") continue;
    const std::string wav = fs::path(e.path()).replace_extension(".wav").string();
    Audio a = decode_audio(wav, 22050, 1);
    std::vector<double> ref;
    std::ifstream in(e.path());
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      const double t = std::stod(line);
      if (t <= a.duration()) ref.push_back(t);
    }
    MusicFeatures mf = analyze_music(a.samples, MusicParams{}, *cpu, wav);
    sum += test::beat_f_measure(ref, mf.beats);
    ++n;
  }
  ASSERT_GT(n, 20);
  const double mean = sum / n;
  std::cout << "mean F-measure over " << n << " annotated songs: " << mean << "\n";
  // The peer measured on these files (essentia.js BeatTrackerMultiFeature) scores 0.77; the
  // project's target is 0.80 (measured: 0.846 at the annotated level alone).
  EXPECT_GE(mean, 0.80);
}

}  // namespace
}  // namespace dg
