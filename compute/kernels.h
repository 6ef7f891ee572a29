// The compute kernels' contracts. Each kernel is a plain function over spans: an input struct,
// an output struct sized by the caller, and validate() that names what is wrong. The CPU and
// the Vulkan backend take the same structs, so a conformance test is a loop over backends.
#pragma once
#include <cstdint>
#include <span>
#include <string>

namespace dg::compute {

// S = X * Y^T. X is rows_x x dim, Y is rows_y x dim, both row-major; S is rows_x x rows_y
// row-major. Eq. 9 of the paper is exactly this once velocity parts are scaled by sqrt(alpha).
struct SimilarityInput {
  std::span<const float> x;
  int64_t rows_x = 0;
  std::span<const float> y;
  int64_t rows_y = 0;
  int dim = 0;
};
struct SimilarityOutput {
  std::span<float> s;
};
std::string validate(const SimilarityInput& in, const SimilarityOutput& out);

// Power spectrogram of a mono signal: frame t covers samples [t*hop, t*hop + nfft), multiplied
// by a periodic Hann window (samples past the end are zero). power[t*bins + k] = |X_t(k)|^2 for
// k in [0, nfft/2], bins = nfft/2 + 1.
struct SpectrogramInput {
  std::span<const float> signal;
  int nfft = 2048;
  int hop = 128;
  int64_t frames = 0;
};
struct SpectrogramOutput {
  std::span<float> power;
};
std::string validate(const SpectrogramInput& in, const SpectrogramOutput& out);
inline int64_t spectrogram_frames(int64_t samples, int nfft, int hop) {
  return samples < nfft ? 0 : 1 + (samples - nfft) / hop;
}

// Onset components (Eq. 3-4): for 1 <= t < frames-1,
//   prev = max(p(t-1,f), p(t-1,f-1), p(t-1,f+1))   (neighbours clamped to the spectrum)
//   d(t,f) = max(p(t,f), p(t+1,f)) - prev  if min(p(t,f), p(t+1,f)) >= prev, else 0;
// d = 0 on the first and last frame. total[t] = D(t) = sum over f of d(t,f), summed in
// increasing f.
struct OnsetInput {
  std::span<const float> power;
  int64_t frames = 0;
  int bins = 0;
};
struct OnsetOutput {
  std::span<float> d;      // frames * bins; may be empty when only D(t) is wanted
  std::span<float> total;  // frames
};
std::string validate(const OnsetInput& in, const OnsetOutput& out);

// Batched path scoring (Eq. 11 and 12). A path is up to max_segments segments, each a run of
// consecutive entries of the feature timeline (stop / intensity arrays): segment j of path p
// starts at seg_offset[p*max_segments+j] and has seg_length[...] entries (0 = unused). The
// segments, concatenated, give the path's features for window steps tau = 0, 1, ...; steps past
// `window` are ignored and missing steps count as zero.
//   beat_score[p]      = sum_tau stop(tau; p) * music_beat[tau]
//   intensity_score[p] = sum_tau intensity(tau; p) * music_intensity[tau]
//   reuse_score[p]     = sum_tau reuse(tau; p)   (when `reuse` is given: a penalty per timeline
//                        entry for replaying library frames; its own output, so that the caller
//                        weighs it, and can refuse paths over a bound)
struct PathScoreInput {
  std::span<const float> stop;
  std::span<const float> intensity;
  std::span<const int32_t> seg_offset;
  std::span<const int32_t> seg_length;
  int paths = 0;
  int max_segments = 0;
  int window = 0;
  std::span<const float> music_beat;       // window entries
  std::span<const float> music_intensity;  // window entries
  std::span<const float> reuse;            // as long as stop, or empty (no penalty)
  // The mood term: the motion energy of each timeline entry and the music's energy target of
  // each window entry, on one scale; both empty: no mood term.
  std::span<const float> energy = {};       // as long as stop, or empty
  std::span<const float> music_energy = {}; // window entries when energy is given
};
struct PathScoreOutput {
  std::span<float> beat_score;
  std::span<float> intensity_score;
  std::span<float> reuse_score;  // paths entries when reuse is given; may be empty otherwise
  // The mood term: sum over the window of |energy - music_energy|. paths entries when energy is
  // given; may be empty otherwise.
  std::span<float> mood_score = {};
};
std::string validate(const PathScoreInput& in, const PathScoreOutput& out);

}  // namespace dg::compute
