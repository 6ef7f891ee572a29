// Synthetic songs with exact answers for the music tests.
#pragma once
#include <vector>

namespace dg::test {

// Clicks (10 ms 1 kHz bursts) at the given times, at `rate` Hz, `length` s long.
std::vector<float> click_track(const std::vector<double>& times, double length, int rate);
// Beat times of a tempo ramp from bpm0 to bpm1 over `length` s, first beat at t0.
std::vector<double> ramp_beats(double bpm0, double bpm1, double t0, double length);
// A steady pulse (kick and bass on every beat, no accents) with a new chord on every bar of
// `meter` beats: the bar lines are audible only through the chord changes.
std::vector<float> chord_song(double bpm, int meter, int bars, int rate, std::vector<double>* beats,
                              std::vector<double>* downbeats);
// mir_eval's beat F-measure (one-to-one matching within +-window).
double beat_f_measure(const std::vector<double>& reference, const std::vector<double>& estimated, double window = 0.07);

}  // namespace dg::test
