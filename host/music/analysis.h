// Music analysis (paper Sec. III): power spectrogram and onset components on the compute
// backend, then beats (autocorrelation tempo, pulse-train phase, local refinement), chord
// change at beats and the bar structure (ASC_beat), and melody intensity (ASC_intensity).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/io/loudness.h"
#include "host/util/block_store.h"
#include "host/util/params.h"

namespace dg {

struct MusicParams {
  int sample_rate = 22050;      // analysis rate
  int nfft = 2048;              // STFT window
  int hop = 128;                // STFT hop
  double tempo_min = 55;        // BPM
  double tempo_max = 215;       // BPM
  // The tempo is the level whose pulse hierarchy best explains the novelty (a comb over 1-4 x the
  // period, Davies & Plumbley 2007), weighted by a log-normal prior (Ellis 2007) centred on the
  // 2 Hz resonance of tapping (120 BPM, van Noorden & Moelants 1999). Its width, 0.7 octave, is
  // the half-width of the 70-180 BPM band a dancer steps in comfortably: within the band the comb
  // decides; the prior breaks the near-ties between octave levels.
  double tempo_prior = 120;     // BPM: centre of the log-normal tempo prior (octave errors)
  double tempo_prior_width = 0.7;  // octaves
  double tempo_window = 8;      // s: window of the local tempo estimate (tempo changes)
  double local_tempo_min = 0.8;   // the local period is searched in [min, max] x the global one
  double local_tempo_max = 1.25;
  double local_tempo_lag_span = 1.3;  // autocorrelation lags of a local window: up to 3 x span x period
  double tightness = 100;       // how strongly beat intervals stay near the local period
  double chord_max_hz = 500;    // Eq. 5-6 band upper edge
  double melody_min_hz = 250;   // Eq. 7 band
  double melody_max_hz = 1000;
  double intensity_smooth = 0.5;  // s
  double intensity_range_db = 80; // dB: ASC_intensity is floored this far below its maximum
  double lowest_band_hz = 60;     // Hz: upper edge of the lowest octave band of the novelty
  double high_band_hz = 1500;     // Hz: the snare-and-hat band: the octave bands above this (a snare's noise and the hats lie above it, its shell below)
  double low_band_hz = 250;       // Hz: upper edge of the kick-and-bass band that tells a beat from its off-beat
  double swing_share = 0.25;      // an onset a third of a beat after the tracked one, this strong (x the beat's), marks it a swung off-beat
  double subdivision_floor = 0.05;  // both thirds of a compound beat carry at least this share of its onset
  double chroma_min_hz = 100;     // Hz: band of the beat-synchronous chroma (harmonic change at bar lines)
  double chroma_max_hz = 2000;
  double bar_repetition_weight = 1;  // bar-length repetition against the harmonic change: one standardised unit each
  double half_bar_weight = 1;        // the half-bar change against the one-beat harmonic change: one standardised unit each
  double timbre_bar_weight = 1;      // the timbre change across two-beat windows: one standardised unit, as the half-bar change
  double backbeat_weight = 1;        // the backbeat cue against the harmonic change: one standardised unit each
  double meter_change_cost = 8;   // the bar decoder's price of a change of metre: the evidence of four clear bars
  double novelty_mean_window = 0.25;  // s: half-width of the local mean removed from the novelty
  double onset_threshold = 0.3;   // onset density counts peaks of D(t) above this x its 95th percentile
  double beat_floor = 0.5;      // ASC_beat at a beat without chord change (mean over beats is 1)
  double min_duration = 2;      // s: shorter songs are refused
  // The spectral stages run over blocks of this many frames (memory and speed, not results). A block's
  // power, log power and d(t,f) (12 KB a frame together) stay in the cache between the passes at 512;
  // at 4096 (50 MB) each pass went to memory, and a 60 s song's `beats` took 0.62 s against 0.40 s.
  int block_frames = 512;
  // A song up to this long keeps each frame's chroma, spectral envelope and chord peaks (about
  // 250 B a frame: 25 MB at 10 minutes) for the beat-synchronous features; a longer one decodes again for them once its
  // beats are known, so that it holds only the few floats a frame of its onset curves. The
  // results are the same either way; holding saves a 60 s song's second pass (0.07 s of 0.45).
  double hold_chroma_s = 600;
  // dB below the song's peak: the spectral envelope is log(1 + band power / a sine's this loud), near
  // 16-bit quantisation noise in one bin (about -128 dB at 2048 points), so that it is a log over
  // music's whole range (the chroma's -30 dB reference flattens most of the envelope).
  double timbre_floor_db = -120;
  double chroma_reference_db = -30;  // dB below the song's peak: the chroma's log compression is relative to a sine this loud
  static const std::vector<ParamDecl<MusicParams>>& params();
  static const std::vector<ParamRule>& param_rules();
};

struct MusicFeatures {
  double duration = 0;
  double tempo_bpm = 0;
  int meter = 4;                     // beats per bar (the most common one where the metre changes)
  int subdivision = 2;               // 2: simple metre; 3: compound (6/8 is meter 2, subdivision 3)
  // In [0, 1]: erf(z / sqrt 2) of z, the paired t statistic of the chosen bar phase's per-beat
  // evidence over the runner-up phase's (one less the two-sided p-value of that lead by chance).
  double downbeat_confidence = 0;
  std::vector<double> beats;         // s
  std::vector<int> beat_in_bar;      // 1 = downbeat
  std::vector<double> downbeats;     // s
  std::vector<double> chord_change;  // Eq. 6 sum of P_diff, per beat
  std::vector<double> asc_beat;      // per beat, normalised (mean 1)
  double frame_rate = 0;             // onset / intensity frames per second
  double frame_time0 = 0;            // s: time of frame 0
  // Per onset frame, with hold-chroma-s's limits (past them in a temporary file):
  BlockStore<float> onset;           // D(t)
  BlockStore<float> intensity;       // ASC_intensity(t) (Eq. 7), log-compressed and smoothed
  // The song's mood (Sec. III, "Musical Mood"): how loud (BS.1770) and how dense its onsets.
  Loudness loudness;
  double onset_density = 0;          // onsets per second
  std::vector<std::string> warnings;
  bool silent = false;
  // On an output frame grid of `frames` frames at `fps`: ASC_beat at the nearest frame of each
  // beat (0 elsewhere), and ASC_intensity interpolated.
  std::vector<float> beat_on_grid(double fps, size_t frames) const;
  std::vector<float> intensity_on_grid(double fps, size_t frames) const;
  // The same values, each given to `emit` in frame order (nothing held).
  void beat_grid(double fps, size_t frames, const std::function<void(float)>& emit) const;
  void intensity_grid(double fps, size_t frames, const std::function<void(float)>& emit) const;
};

// `mono` at params.sample_rate. Its loudness is `measured` where given (the source's own channels
// and rate), else measured on `mono`. Throws dg::Error(Input) when the song is too short.
MusicFeatures analyze_music(const std::vector<float>& mono, const MusicParams& params, compute::Backend& backend,
                            const std::string& name, const Loudness* measured = nullptr);

// Decodes (any FFmpeg format) and analyses.
MusicFeatures analyze_music_file(const std::string& path, const MusicParams& params, compute::Backend& backend);

// A level of the tempo stage's metrical hierarchy: its beat period (frames); the product that
// ranks it (the comb, the tempo prior and the square root of the objective); and the evidence
// alone: its comb (the pulse hierarchy's autocorrelation), the beat tracker's objective there
// (the mean novelty at the beats it finds) and the backbeat at its beats (BackbeatAlternation).
struct BackbeatAlternation {
  double t = 0;      // Welch's t of the high-band accent at even against odd beats (its magnitude)
  double depth = 0;  // |even - odd| over their mean: 1 where one parity's accent is three times the other's
  bool holds() const;
};
struct TempoLevel {
  double period = 0, score = 0, comb = 0, objective = 0;
  BackbeatAlternation backbeat{};
};
// The level the tempo stage keeps (an index into `levels`, -1 for none): the best product, unless
// a level 3:2 faster beats that one on the comb and on the objective both (then the best such by
// the comb); then, if the level at twice the kept one's period carries a backbeat, that one.
// Other octave levels, and slower 3:2 ones, never overrule the product (analysis.cpp says why).
int choose_tempo_level(const std::vector<TempoLevel>& levels);

}  // namespace dg
