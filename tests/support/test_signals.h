// Synthetic songs with exact answers for the music tests.
#pragma once
#include <vector>

#include "host/music/analysis.h"

namespace dg::test {

// Clicks (10 ms 1 kHz bursts) at the given times, at `rate` Hz, `length` s long.
std::vector<float> click_track(const std::vector<double>& times, double length, int rate);
// Beat times of a tempo ramp from bpm0 to bpm1 over `length` s, first beat at t0.
std::vector<double> ramp_beats(double bpm0, double bpm1, double t0, double length);
// A steady pulse (kick and bass on every beat, no accents) with a new chord on every bar of
// `meter` beats: the bar lines are audible only through the chord changes.
std::vector<float> chord_song(double bpm, int meter, int bars, int rate, std::vector<double>* beats,
                              std::vector<double>* downbeats);
// A song of sections in given metres at `bpm` (the beat: a quarter in x/4, a dotted quarter in
// 6/8): a kick and a bass note on every beat, the downbeat's kick louder (an accented downbeat), a
// hi-hat tick on every subdivision, and a new chord on every bar.
struct MetreSection {
  int beats_per_bar = 4;
  int subdivision = 2;  // 2: simple; 3: compound
  int bars = 8;
};
struct MetreSong {
  std::vector<float> samples;
  std::vector<double> beats, downbeats;
};
MetreSong metre_song(double bpm, const std::vector<MetreSection>& sections, int rate);
// Four-on-the-floor with the loudest onsets on the off-beat (an open hi-hat and a chord stab half
// a beat after each beat, as in house or ska), the kick and bass on the beat.
MetreSong offbeat_song(double bpm, int bars, int rate);
// A vamp on one chord (no harmonic change at all) with a rock backbeat: the kick on beats 1 and 3,
// the snare on 2 and 4, the bass and the chord on every beat, hats on every eighth.
MetreSong backbeat_song(double bpm, int bars, int rate);
// A slow backbeat with busy off-beats, as in reggae or a rock ballad: the kick on beats 1 and 3,
// the snare on 2 and 4, and on every off-beat a chord stab (the skank), a bass note and a hat, as
// loud as the beats, so the eighth notes sound a pulse twice the tempo, nearer the tempo prior.
MetreSong slow_backbeat_song(double bpm, int bars, int rate);
// A rock backbeat in four (the kick on beats 1 and 3, the snare on 2 and 4, hats on every eighth)
// under chords that change every three beats: the harmony alone would make bars of three.
MetreSong three_beat_chords_backbeat_song(double bpm, int bars, int rate);
// A chord per bar with a passing chord on beat 3 (the chord a fourth up: I I IV I), the snare on 2
// and 4, the kick on 1 and on the off-beat after 3: the harmony changes on beats 1, 3 and 4.
MetreSong passing_chord_song(double bpm, int bars, int rate);
// Straight time for `intro_bars` (the kick and a chord on every beat, soft hats on the eighths),
// then swung: a soft kick on the beat and, two thirds of a beat after it, a loud hat and a chord
// stab, the loudest onset of each beat.
MetreSong swing_after_straight_intro_song(double bpm, int intro_bars, int bars, int rate);
// A vamp on one chord (no harmonic change) with a kick on every beat and even hats (no accent,
// no backbeat), with a wash of noise above the chroma's band in odd bars: only the change of
// texture at each bar line tells where a bar starts.
MetreSong texture_song(double bpm, int bars, int rate);
// A 3:2 polyrhythm: the stated pulse at `bpm` (kick and bass, chords changing every four beats)
// against a brighter, equally loud pulse three times per two beats.
MetreSong hemiola_song(double bpm, int bars, int rate);
// The music analysis with default parameters on the CPU backend.
MusicFeatures analyse_on_cpu(const std::vector<float>& samples);
// The largest distance from a truth time (at or after `from` s) to its nearest estimate.
double worst_miss(const std::vector<double>& truth, const std::vector<double>& estimated, double from = 0);
// mir_eval's beat F-measure (one-to-one matching within +-window).
double beat_f_measure(const std::vector<double>& reference, const std::vector<double>& estimated, double window = 0.07);

}  // namespace dg::test
