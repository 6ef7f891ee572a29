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

// The candidate transitions of one similarity tile (host/graph/candidates), fused with the tile's
// similarities so that only the candidates leave the device. The tile is rows [r0, r1) and
// columns [c0, c1) of S = X * Y^T over the library's `frames` frames; x holds the rows' frames with
// a one-frame halo, [hr0, hr1) = [max(0, r0 - 1), min(frames, r1 + 1)), and y the columns' frames
// [hc0, hc1) likewise. clip_end_x / clip_end_y give, for each of those frames, one past the last
// frame of its clip (two frames share a clip when their clip_end is equal). A pair (i, j) with
// v = S(i, j) is a candidate when all of these hold:
//   - j >= j0(i) = i + 1, raised to min(i + max(gap, 1), clip_end(i)) when clip_end(i) > i + 1;
//   - v >= threshold, and v >= min(row_need[i - r0], col_need[j - c0]) (the rows' admission bars);
//   - v is a local maximum over its 8 neighbours that share its clips: strictly above the row's
//     left neighbour and the three in row i - 1, at least the right neighbour and the three in
//     row i + 1 (one maximum per plateau).
// The candidates come out sorted by (i, j): at most `capacity` of them, with `count` the number
// there are (when it exceeds capacity, call again with more room). best_similarity is the largest
// v over the eligible pairs (j >= j0(i)), candidate or not (-inf when there are none): what the
// graph build reports when no pair reaches the threshold.
struct TileMaximum {
  uint32_t i = 0, j = 0;  // library frames
  float similarity = 0;
};
struct TileMaximaInput {
  std::span<const float> x, y;
  int dim = 0;
  int64_t frames = 0, r0 = 0, r1 = 0, c0 = 0, c1 = 0;
  std::span<const int32_t> clip_end_x, clip_end_y;  // hr1 - hr0 and hc1 - hc0 entries
  std::span<const float> row_need, col_need;        // r1 - r0 and c1 - c0 entries
  float threshold = 0;
  int gap = 0;
};
struct TileMaximaOutput {
  std::span<TileMaximum> maxima;  // capacity
  int64_t count = 0;
  float best_similarity = 0;
};
std::string validate(const TileMaximaInput& in, const TileMaximaOutput& out);
// The rule above applied to the tile's similarities with their halo, s ((hr1 - hr0) x (hc1 - hc0),
// row-major): the CPU reference, in (i, j) order, into out (count set, at most capacity written).
void select_tile_maxima(const TileMaximaInput& in, const float* s, TileMaximaOutput& out);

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
//   mood_score[p]      = sum_tau |energy(tau; p) - music_energy[tau]|   (when `energy` is given)
//   skate_score[p]     = sum_tau skate(tau; p)   (when `skate` is given: how fast the feet skate
//                        on the floor at each entry; its own output, weighed by the caller)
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
  std::span<const float> skate = {};        // as long as stop, or empty (no skate term)
};
struct PathScoreOutput {
  std::span<float> beat_score;
  std::span<float> intensity_score;
  std::span<float> reuse_score;  // paths entries when reuse is given; may be empty otherwise
  // The mood term: sum over the window of |energy - music_energy|. paths entries when energy is
  // given; may be empty otherwise.
  std::span<float> mood_score = {};
  std::span<float> skate_score = {};  // paths entries when skate is given; may be empty otherwise
};
std::string validate(const PathScoreInput& in, const PathScoreOutput& out);

}  // namespace dg::compute
