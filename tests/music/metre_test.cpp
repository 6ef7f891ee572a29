// The metrical level, beat phase, downbeats and metre: synthetic songs with exact answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "tests/support/midi_truth.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

constexpr auto& analyse = test::analyse_on_cpu;

using test::worst_miss;

struct MetreCase {
  int beats_per_bar, subdivision;
  double bpm;
  int meter, subdivision_out;  // what the json says: 6/8 is 2 beats of 3
};

class AccentedMetre : public ::testing::TestWithParam<MetreCase> {};

// Every downbeat within 20 ms (after the first bar, where the decoder has no past), no extra
// downbeat, and the metre and subdivision right.
TEST_P(AccentedMetre, MetreAndEveryDownbeatWithinTwentyMilliseconds) {
  const MetreCase c = GetParam();
  const auto song = test::metre_song(c.bpm, {{c.beats_per_bar, c.subdivision, 12}}, 22050);
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_NEAR(mf.tempo_bpm, c.bpm, 0.02 * c.bpm);
  EXPECT_EQ(mf.meter, c.meter);
  EXPECT_EQ(mf.subdivision, c.subdivision_out);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_LE(worst_miss(song.downbeats, mf.downbeats, song.downbeats[1] - 0.01), 0.020);
  EXPECT_LE(worst_miss(mf.downbeats, song.downbeats), 0.020);
  EXPECT_GE(mf.downbeat_confidence, 0.9);
  EXPECT_LE(mf.downbeat_confidence, 1.0);
}
INSTANTIATE_TEST_SUITE_P(Metres, AccentedMetre,
                         ::testing::Values(MetreCase{3, 2, 100, 3, 2}, MetreCase{4, 2, 120, 4, 2},
                                           MetreCase{2, 3, 100, 2, 3}, MetreCase{4, 2, 95, 4, 2}),
                         [](const auto& test_info) {
                           const MetreCase& c = test_info.param;
                           return c.subdivision == 3 ? std::string("SixEight") : std::to_string(c.beats_per_bar) + "_4_at_" +
                                                                                     std::to_string(int(c.bpm));
                         });

// A change from 4/4 to 3/4 part way is followed: each section's downbeats and bar lengths.
TEST(Metre, AChangeFromFourToThreeIsFollowed) {
  const auto song = test::metre_song(110, {{4, 2, 8}, {3, 2, 12}}, 22050);
  const MusicFeatures mf = analyse(song.samples);
  ASSERT_EQ(mf.beats.size(), mf.beat_in_bar.size());
  EXPECT_LE(worst_miss(song.downbeats, mf.downbeats, song.downbeats[1] - 0.01), 0.020);
  EXPECT_LE(worst_miss(mf.downbeats, song.downbeats), 0.020);
  const double change = song.downbeats[8];
  int bar_before = 0, bar_after = 0;  // the longest bar (highest beat_in_bar) in each section
  for (size_t i = 0; i < mf.beats.size(); ++i) {
    if (mf.beats[i] < change - 0.1) bar_before = std::max(bar_before, mf.beat_in_bar[i]);
    else bar_after = std::max(bar_after, mf.beat_in_bar[i]);
  }
  EXPECT_EQ(bar_before, 4);
  EXPECT_EQ(bar_after, 3);
  EXPECT_EQ(mf.meter, 3);  // the most common: 36 beats in bars of 3 against 32 in bars of 4
}

// The loudest onsets on the off-beat, the kick and bass on the beat: the beats land on the beat.
TEST(Metre, LoudOffBeatsDoNotPullTheBeatOffTheKick) {
  const auto song = test::offbeat_song(124, 12, 22050);
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_NEAR(mf.tempo_bpm, 124, 2.5);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_LE(worst_miss(mf.beats, song.beats), 0.020);
}

// A straight intro, then swing whose swung eighth is each beat's loudest onset: the tracker rides
// the beat through the intro and the swung eighth after it. Where it rides the swung eighth, the
// beat is the onset a third of a beat later; in the intro, where nothing sounds there, the beats
// stay where they are. (Decided over the whole song, the intro's beats moved into silence and were
// trimmed with it: a fluidsynth render of the shared boogi_marabi lost its first 9 s of beats.)
// The decision is taken over the 17 beats around each beat, so those within 8 beats of the change
// may stay where the tracker put them.
TEST(Metre, ASwungSectionMovesOnlyItsOwnBeatsOntoTheBeat) {
  for (double bpm : {100.0, 140.0}) {
    SCOPED_TRACE(bpm);
    const int intro_bars = 6;
    const auto song = test::swing_after_straight_intro_song(bpm, intro_bars, 24, 22050);
    const MusicFeatures mf = analyse(song.samples);
    EXPECT_NEAR(mf.tempo_bpm, bpm, bpm * 0.02);
    // The truth and the found beats more than 8 beats from the change, each side.
    const double change = song.beats[intro_bars * 4], beat = 60 / bpm;
    auto side = [&](const std::vector<double>& beats, bool before) {
      std::vector<double> out;
      for (double t : beats)
        if (before ? t < change - 8.5 * beat : t > change + 8.5 * beat) out.push_back(t);
      return out;
    };
    const std::vector<double> intro = side(song.beats, true), swing = side(song.beats, false);
    const std::vector<double> found_intro = side(mf.beats, true), found_swing = side(mf.beats, false);
    ASSERT_FALSE(found_intro.empty());
    EXPECT_LE(worst_miss(intro, mf.beats), 0.030);
    EXPECT_LE(worst_miss(found_intro, song.beats), 0.030);
    EXPECT_LE(worst_miss(swing, mf.beats), 0.030);
    EXPECT_LE(worst_miss(found_swing, song.beats), 0.030);
  }
}

// A slow backbeat under off-beats as loud as the beats: the eighth notes make a pulse at twice the
// tempo, nearer the tempo prior (120 BPM) than the beat is, and without the backbeat test 72 and
// 78 BPM come out at double tempo. The snare on 2 and 4 tells the beat level (Goto 2001): the
// tempo, and the beats on the kick and snare, not on the off-beats between them.
TEST(Metre, ASlowBackbeatUnderBusyOffBeatsKeepsTheBeatLevel) {
  for (double bpm : {72.0, 78.0, 84.0}) {
    SCOPED_TRACE(bpm);
    const auto song = test::slow_backbeat_song(bpm, 10, 22050);
    const MusicFeatures mf = analyse(song.samples);
    EXPECT_NEAR(mf.tempo_bpm, bpm, bpm * 0.02);
    EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
    EXPECT_LE(worst_miss(mf.beats, song.beats), 0.020);
  }
}

// Three strokes against two beats, as loud as the pulse: the stated pulse, not the hemiola's.
// With no harmonic change to place the bar lines, the backbeat does: the bars start on the kick's
// beats (1 or 3), never on the snare's (2 and 4).
TEST(Metre, TheBackbeatPutsTheBarsOnTheKickNotTheSnare) {
  const auto song = test::backbeat_song(112, 16, 22050);
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_TRUE(mf.meter == 4 || mf.meter == 2) << mf.meter;
  ASSERT_GE(mf.downbeats.size(), 8u);
  std::vector<double> strong;  // beats 1 and 3
  for (size_t i = 0; i < song.beats.size(); i += 2) strong.push_back(song.beats[i]);
  EXPECT_LE(worst_miss(mf.downbeats, strong), 0.020);
}

// Chords every three beats over a rock backbeat: the harmony's bars are of three, but a bar of
// three cannot keep the snare on every other beat, bar after bar. The backbeat makes the bars even,
// and they start on the kick's beats (1 or 3), never on the snare's.
TEST(Metre, ABackbeatKeepsBarsOfThreeOut) {
  const auto song = test::three_beat_chords_backbeat_song(112, 12, 22050);
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_TRUE(mf.meter == 4 || mf.meter == 2) << mf.meter;
  for (int b : mf.beat_in_bar) EXPECT_LE(b, 4);
  ASSERT_GE(mf.downbeats.size(), 6u);
  std::vector<double> strong;  // beats 1 and 3
  for (size_t i = 0; i < song.beats.size(); i += 2) strong.push_back(song.beats[i]);
  EXPECT_LE(worst_miss(mf.downbeats, strong), 0.020);
}

// A passing chord on beat 3 changes the harmony there and on beat 4 as much as the bar line does on
// beat 1, and the backbeat scores beats 1 and 3 alike: only the chord that holds for the first half
// of the bar (the change across two-beat windows, in chroma and in timbre) puts the bar lines on
// beat 1. (Either cue alone does; without both, --half-bar-weight 0 --timbre-bar-weight 0, the
// bars start on beat 3.)
// Every beat and every downbeat of a song in four within 20 ms (after the first bar), no extra one.
void expect_bars_of_four_on_the_downbeats(const test::MetreSong& song) {
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_EQ(mf.meter, 4);
  EXPECT_LE(worst_miss(song.downbeats, mf.downbeats, song.downbeats[1] - 0.01), 0.020);
  EXPECT_LE(worst_miss(mf.downbeats, song.downbeats), 0.020);
}

TEST(Metre, APassingChordOnBeatThreeDoesNotMoveTheBarLine) {
  expect_bars_of_four_on_the_downbeats(test::passing_chord_song(112, 16, 22050));
}

// A vamp on one chord with a wash of noise in every other bar: no cue but the change of the
// spectral envelope across two-beat windows marks beat 1. (Without it, --timbre-bar-weight 0, the
// bars start on beat 2.)
TEST(Metre, AChangeOfTextureAtTheBarLineOpensTheBar) {
  expect_bars_of_four_on_the_downbeats(test::texture_song(112, 16, 22050));
}

// The downbeat confidence is erf(z / sqrt 2), z the paired t statistic of the chosen bar phase's
// lead over the runner-up. Where the cues place every bar line, the lead is well over 1.645 standard
// errors (0.9): bars of three and four opened by a chord change, and bars whose passing chords and
// backbeat leave only the half-bar change to tell beat 1 from beat 3 (there the decoder rules bars of
// three out, and the end-state margin used before read 0). Where nothing marks beat 1 (identical
// clicks; a kick and snare alone, beat 1 and beat 3 alike), the lead is within 0.674 standard
// errors (0.5).
TEST(Metre, TheDownbeatConfidenceSaysHowClearlyTheCuesPlaceTheBars) {
  for (int beats_per_bar : {3, 4}) {
    SCOPED_TRACE(beats_per_bar);
    EXPECT_GE(analyse(test::metre_song(110, {{beats_per_bar, 2, 12}}, 22050).samples).downbeat_confidence, 0.9);
  }
  EXPECT_GE(analyse(test::passing_chord_song(112, 16, 22050).samples).downbeat_confidence, 0.9);
  std::vector<double> clicks;
  for (double t = 0.3; t < 20; t += 0.5) clicks.push_back(t);
  EXPECT_LT(analyse(test::click_track(clicks, 20.5, 22050)).downbeat_confidence, 0.5);
  EXPECT_LT(analyse(test::backbeat_song(112, 16, 22050).samples).downbeat_confidence, 0.5);
}

TEST(Metre, AThreeAgainstTwoPolyrhythmKeepsTheStatedPulse) {
  const auto song = test::hemiola_song(100, 12, 22050);
  const MusicFeatures mf = analyse(song.samples);
  EXPECT_NEAR(mf.tempo_bpm, 100, 2);
  EXPECT_LE(worst_miss(song.beats, mf.beats, 1.0), 0.020);
  EXPECT_LE(worst_miss(mf.beats, song.beats), 0.020);
  EXPECT_EQ(mf.meter, 4);
}

// Beat F at the annotated level; for a beat faster than 180 BPM or slower than 70 BPM, the better
// of that level and its half or double (a dancer may step at either).
double beat_f_any_dance_level(const std::vector<double>& ref, const std::vector<double>& est) {
  double f = test::beat_f_measure(ref, est);
  if (ref.size() < 2) return f;
  std::vector<double> gaps;
  for (size_t i = 1; i < ref.size(); ++i) gaps.push_back(ref[i] - ref[i - 1]);
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const double bpm = 60 / gaps[gaps.size() / 2];
  if (bpm > 180)
    for (int phase : {0, 1}) {
      std::vector<double> half;
      for (size_t i = phase; i < ref.size(); i += 2) half.push_back(ref[i]);
      f = std::max(f, test::beat_f_measure(half, est));
    }
  if (bpm < 70) {
    std::vector<double> twice;
    for (size_t i = 0; i < ref.size(); ++i) {
      twice.push_back(ref[i]);
      if (i + 1 < ref.size()) twice.push_back(0.5 * (ref[i] + ref[i + 1]));
    }
    f = std::max(f, test::beat_f_measure(twice, est));
  }
  return f;
}

// The shared MIDI files rendered with fluidsynth, their exact beats and bars from the tempo map
// (scripts/eval-beats measures the same set, with mir_eval). Files outside the supported metres
// (5/4) and the human-timed Groove performance are reported, not counted.
// Issue 15's targets are beat F 0.90 and downbeat F 0.85. The floors below are what the analysis
// reaches today (measured 0.908 and 0.656, metre 14 of 14, on these 22.05 kHz renders; 0.894,
// 0.623 before the truth followed music004's notes and the swing was judged around each beat;
// 0.581 and 13 before the timbre cue; 0.510 and 13 before the backbeat and bar-repetition cues),
// held so that they do not slip while the gap is worked on. (scripts/eval-beats renders at 44.1 kHz, where
// coconut_run2 is tracked at 2/3 of its tempo unless the faster level's evidence is
// heard: 0.876 -> 0.918 there.)
TEST(Metre, MidiRendersKeepTheirBeatsBarsAndMetres) {
  DG_REQUIRE_DATA(data);
  if (std::system("command -v fluidsynth > /dev/null") != 0 || !std::filesystem::exists("/usr/share/sounds/sf2/FluidR3_GM.sf2")) {
    if (test::in_ci()) FAIL() << "fluidsynth or its General MIDI soundfont is missing";
    GTEST_SKIP() << "fluidsynth not installed";
  }
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (auto& e : fs::recursive_directory_iterator(data + "/midi"))
    if (e.path().extension() == ".mid") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const std::string dir = test::temp_dir("midi-renders");
  auto cpu = compute::make_cpu_backend();
  double beat_sum = 0, down_sum = 0;
  int counted = 0, metre_right = 0;
  for (const fs::path& mid : files) {
    const test::MidiTruth truth = test::read_midi_truth(mid.string());
    const bool counts = truth.one_metre && truth.meter >= 2 && truth.meter <= 4 && mid.string().find("/groove/") == std::string::npos;
    const std::string wav = dir + "/" + mid.stem().string() + ".wav";
    const std::string cmd = "fluidsynth -ni -q /usr/share/sounds/sf2/FluidR3_GM.sf2 '" + mid.string() + "' -F '" + wav + "' -r 22050 > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << mid;
    // The tempo map's length, not the render's (fluidsynth adds a reverb tail); two minutes at most.
    const double crop = std::min(truth.length + 0.5, 120.0);
    Audio a = decode_audio(wav, 22050, 1);
    a.samples.resize(std::min<size_t>(a.samples.size(), static_cast<size_t>(crop * 22050)));
    const MusicFeatures mf = analyze_music(a.samples, MusicParams{}, *cpu, wav);
    std::vector<double> beats, downbeats;
    for (double t : truth.beats) if (t <= crop) beats.push_back(t);
    for (double t : truth.downbeats) if (t <= crop) downbeats.push_back(t);
    const double bf = beat_f_any_dance_level(beats, mf.beats), df = test::beat_f_measure(downbeats, mf.downbeats);
    const bool metre_ok = mf.meter == truth.meter && mf.subdivision == truth.subdivision;
    std::printf("%-40s beat F %.3f  downbeat F %.3f  metre %d/%d (%d/%d)%s%s\n", mid.filename().c_str(), bf, df, mf.meter,
                mf.subdivision, truth.meter, truth.subdivision, counts ? "" : "  not counted",
                truth.grid_lead_ticks != 0 ? "  (beats moved onto the notes, off the grid)" : "");
    if (!counts) continue;
    ++counted;
    beat_sum += bf, down_sum += df, metre_right += metre_ok;
    if (truth.meter == 3 || truth.subdivision == 3) {
      EXPECT_TRUE(metre_ok) << mid << ": a triple or compound metre missed";
    }
  }
  ASSERT_GE(counted, 10);
  std::printf("MIDI renders: %d counted, beat F %.3f, downbeat F %.3f, metre right %d\n", counted, beat_sum / counted,
              down_sum / counted, metre_right);
  EXPECT_GE(beat_sum / counted, 0.88);
  EXPECT_GE(down_sum / counted, 0.60);
  EXPECT_GE(metre_right, counted);
}

// The shared annotated songs (GTZAN, Ballroom, the madmom sample), each file's beats and bar
// positions from its .beats: the beat F target of the metre issue (0.90, at the dance levels as
// above) is met, and so are the downbeat F target (0.70; 0.709 measured) and the metre target (21
// of 23, measured 21). Every song annotated in three must come out in three.
TEST(Metre, AnnotatedSongsKeepTheirBeatsBarsAndMetres) {
  DG_REQUIRE_DATA(data);
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (auto& e : fs::recursive_directory_iterator(data + "/audio_beats"))
    if (e.path().extension() == ".beats") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  auto cpu = compute::make_cpu_backend();
  double beat_sum = 0, down_sum = 0;
  int metre_right = 0;
  std::vector<double> right_bars, wrong_bars;  // the downbeat confidence of the songs whose downbeat F is >= 0.8, and of the others
  for (const fs::path& ann : files) {
    const std::string wav = fs::path(ann).replace_extension(".wav").string();
    const Audio a = decode_audio(wav, 22050, 1);
    std::vector<double> beats, downbeats;
    int meter = 0;
    std::ifstream in(ann);
    std::string line;
    while (std::getline(in, line)) {
      double t;
      int position;
      if (line.empty() || line[0] == '#' || std::sscanf(line.c_str(), "%lf %d", &t, &position) != 2) continue;
      if (t > a.duration()) continue;
      beats.push_back(t);
      if (position == 1) downbeats.push_back(t);
      meter = std::max(meter, position);
    }
    ASSERT_GE(beats.size(), 4u) << ann;
    const MusicFeatures mf = analyze_music(a.samples, MusicParams{}, *cpu, wav);
    const double bf = beat_f_any_dance_level(beats, mf.beats), df = test::beat_f_measure(downbeats, mf.downbeats);
    std::printf("%-20s beat F %.3f  downbeat F %.3f  metre %d (%d)\n", ann.stem().c_str(), bf, df, mf.meter, meter);
    beat_sum += bf, down_sum += df, metre_right += mf.meter == meter;
    (df >= 0.8 ? right_bars : wrong_bars).push_back(mf.downbeat_confidence);
    if (meter == 3) {
      EXPECT_EQ(mf.meter, 3) << ann << ": a song in three missed";
    }
  }
  const int n = static_cast<int>(files.size());
  ASSERT_GE(n, 20);
  std::printf("annotated songs: %d, beat F %.3f, downbeat F %.3f, metre right %d\n", n, beat_sum / n, down_sum / n, metre_right);
  EXPECT_GE(beat_sum / n, 0.90);
  EXPECT_GE(down_sum / n, 0.70);
  EXPECT_GE(metre_right, n - 2);
  // The confidence ranks the songs whose bars are right above the others: the share of (right,
  // other) pairs it orders so (the area under the ROC curve; chance is 0.5). 0.71 here; the
  // end-state margin used before gave 0.42, worse than chance.
  ASSERT_FALSE(right_bars.empty() || wrong_bars.empty());
  double ordered = 0;
  for (double r : right_bars)
    for (double w : wrong_bars) ordered += r > w ? 1.0 : r == w ? 0.5 : 0.0;
  const double auc = ordered / double(right_bars.size() * wrong_bars.size());
  std::printf("downbeat confidence: right bars %zu, others %zu, ranked right above the others %.3f of pairs\n", right_bars.size(),
              wrong_bars.size(), auc);
  EXPECT_GE(auc, 0.6);
}

}  // namespace
}  // namespace dg
