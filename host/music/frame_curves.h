// The spectral stages of the music analysis in blocks of frames: each block's power spectrogram
// and onset components (Eq. 3-4) on the compute backend, reduced at once to the few numbers per
// frame that the later stages read. Neither the spectrogram nor d(t,f) is ever held whole, so a
// three-hour song costs a few floats per frame (its chroma, envelope and chord peaks, 250 B more, only up to
// hold-chroma-s: a longer song sums them per beat strip in a second pass), and the result does not depend on the
// block size (frame t reads samples [t hop, t hop + nfft) and Eq. 3 reads frames t - 1 to t + 1:
// each block is computed with one frame of margin on either side).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "compute/backend.h"
#include "host/music/analysis.h"

namespace dg {

// The spectral envelope of a frame: log-compressed mean power in kTimbreBands bands, log-spaced
// from kTimbreMinHz to kTimbreMaxHz (the span of a speech-and-music mel filterbank; Davis &
// Mermelstein 1980). Its change across beats is where instruments enter, leave or change register.
constexpr int kTimbreBands = 24;
constexpr double kTimbreMinHz = 40, kTimbreMaxHz = 11000;
using TimbreBands = std::array<float, kTimbreBands>;

struct FrameCurves {
  int64_t frames = 0;
  std::vector<float> onset;      // D(t), Eq. 4
  std::vector<float> band;       // d(t, f) averaged within each octave band, summed over bands
  std::vector<float> low_band;   // the same over the octave bands below low-band-hz
  std::vector<float> high_band;  // the same over the octave bands above high-band-hz
  std::vector<float> melody_db;  // Eq. 7: 10 log10 of the summed spectral peaks in the melody band
  // Held only where SpectralBlocks is asked to (a song up to hold-chroma-s long): the inputs of
  // the beat-synchronous features, which a longer song computes in a second pass instead.
  std::vector<std::array<float, 12>> chroma;  // log-compressed power folded onto pitch classes
  std::vector<TimbreBands> timbre;            // the spectral envelope (kTimbreBands)
  // The spectral peaks below chord-max-hz (Eq. 5-6's histograms), frame by frame: frame t's are
  // entries [chord_peak_start[t], chord_peak_start[t + 1]), in increasing bin.
  std::vector<uint32_t> chord_peak_start;
  std::vector<uint16_t> chord_peak_bin;
  std::vector<float> chord_peak_power;
};

// One frame's inputs of the beat-synchronous features: its chroma, its spectral envelope and its
// spectral peaks below chord-max-hz (bins and powers, `peaks` of them).
struct SyncFrame {
  int64_t t = 0;
  const std::array<float, 12>* chroma = nullptr;
  const TimbreBands* timbre = nullptr;
  const uint16_t* bins = nullptr;
  const float* power = nullptr;
  size_t peaks = 0;
};

// Sums over strips of frames, [begin[b], end[b]) with both non-decreasing in b (the strips a
// song's beats open): each strip's summed chroma and spectral envelope and, where asked, its histogram of chord-peak
// power by bin (Eq. 5). Fed the frames in increasing t, once each, from the curves held or from a
// second pass over the song; the sums are the same either way, added in the same order.
class StripSums {
 public:
  StripSums() = default;
  StripSums(std::vector<int64_t> begin, std::vector<int64_t> end, int chord_bins);
  void add(const SyncFrame& f);
  size_t size() const { return chroma.size(); }
  int64_t frames(size_t b) const { return end_[b] - begin_[b]; }  // strip b's frame count
  std::vector<std::array<double, 12>> chroma;
  std::vector<std::array<double, kTimbreBands>> timbre;
  std::vector<std::vector<double>> chord_hist;  // chord_bins + 2 bins per strip, or none

 private:
  std::vector<int64_t> begin_, end_;
  size_t first_ = 0, last_ = 0;  // the strips that may hold the next frame: [first_, last_)
};

// Fed the song's mono samples in order, in any pieces; `total_samples` and `peak` (what the
// samples are divided by; 0: left as they are) come from a first pass over it. `hold_sync` keeps
// each frame's chroma and chord peaks in the curves. With a `sync` callback it computes those
// alone and hands each frame to it, holding nothing (the second pass of a long song).
class SpectralBlocks {
 public:
  SpectralBlocks(const MusicParams& p, compute::Backend& backend, int64_t total_samples, double peak, bool hold_sync = true,
                 std::function<void(const SyncFrame&)> sync = {});
  void push(const float* mono, size_t n);
  FrameCurves finish();

 private:
  void process(int64_t t0, int64_t t1);
  void onset_curves(int64_t t0, int64_t t1, int64_t a);
  void sync_inputs(int64_t t0, int64_t t1, int64_t a);
  const MusicParams p_;  // a copy: a temporary at the call site must not dangle
  compute::Backend& backend_;
  double peak_;
  int64_t total_, frames_;
  int bins_;
  bool hold_sync_;
  std::function<void(const SyncFrame&)> sync_;
  std::vector<float> buffer_;  // samples from buffer_start_ on, scaled
  int64_t buffer_start_ = 0;
  int64_t next_frame_ = 0;
  std::vector<int> band_edges_;
  int low_edge_, high_edge_, melody_lo_, melody_hi_, chroma_lo_, chroma_hi_, chord_hi_;
  std::vector<int> pitch_class_;
  std::array<int, kTimbreBands + 1> timbre_edges_{};  // band k is bins [edges[k], edges[k + 1])
  double chroma_reference_, timbre_floor_;
  std::vector<float> power_, log_power_, d_, total_block_;
  std::vector<uint16_t> frame_bins_;  // one frame's chord peaks (the second pass)
  std::vector<float> frame_power_;
  FrameCurves curves_;
};

}  // namespace dg
