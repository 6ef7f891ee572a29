#include "compute/kernels.h"

#include <string>

namespace dg::compute {

std::string validate(const SimilarityInput& in, const SimilarityOutput& out) {
  if (in.dim <= 0) return "similarity: dim must be positive";
  if (in.rows_x < 0 || in.rows_y < 0) return "similarity: negative row count";
  if (in.x.size() < static_cast<size_t>(in.rows_x * in.dim)) return "similarity: x is smaller than rows_x * dim";
  if (in.y.size() < static_cast<size_t>(in.rows_y * in.dim)) return "similarity: y is smaller than rows_y * dim";
  if (out.s.size() < static_cast<size_t>(in.rows_x * in.rows_y)) return "similarity: s is smaller than rows_x * rows_y";
  return {};
}

std::string validate(const SpectrogramInput& in, const SpectrogramOutput& out) {
  if (in.nfft < 16 || (in.nfft & (in.nfft - 1)) != 0) return "spectrogram: nfft must be a power of two >= 16";
  if (in.hop <= 0) return "spectrogram: hop must be positive";
  if (in.frames < 0) return "spectrogram: negative frame count";
  if (in.frames > 0 && static_cast<int64_t>(in.signal.size()) < (in.frames - 1) * in.hop + 1)
    return "spectrogram: signal too short for the frame count";
  if (out.power.size() < static_cast<size_t>(in.frames * (in.nfft / 2 + 1))) return "spectrogram: power is too small";
  return {};
}

std::string validate(const OnsetInput& in, const OnsetOutput& out) {
  if (in.bins <= 0 || in.frames < 0) return "onset: bins must be positive";
  if (in.power.size() < static_cast<size_t>(in.frames * in.bins)) return "onset: power is smaller than frames * bins";
  if (!out.d.empty() && out.d.size() < static_cast<size_t>(in.frames * in.bins)) return "onset: d is too small";
  if (out.total.size() < static_cast<size_t>(in.frames)) return "onset: total is too small";
  return {};
}

std::string validate(const PathScoreInput& in, const PathScoreOutput& out) {
  if (in.paths < 0 || in.max_segments <= 0 || in.window <= 0) return "path_score: paths, max_segments and window must be positive";
  const size_t n = static_cast<size_t>(in.paths) * in.max_segments;
  if (in.seg_offset.size() < n || in.seg_length.size() < n) return "path_score: segment arrays are too small";
  if (in.stop.size() != in.intensity.size()) return "path_score: stop and intensity differ in length";
  if (!in.reuse.empty() && in.reuse.size() != in.stop.size()) return "path_score: reuse and stop differ in length";
  if (!in.reuse.empty() && out.reuse_score.size() < static_cast<size_t>(in.paths)) return "path_score: reuse_score is too small";
  if (in.music_beat.size() < static_cast<size_t>(in.window) || in.music_intensity.size() < static_cast<size_t>(in.window))
    return "path_score: music windows are shorter than window";
  if (!in.energy.empty() && in.energy.size() != in.stop.size()) return "path_score: energy and stop differ in length";
  if (!in.energy.empty() && in.music_energy.size() < static_cast<size_t>(in.window))
    return "path_score: music_energy is shorter than window";
  if (!in.energy.empty() && out.mood_score.size() < static_cast<size_t>(in.paths)) return "path_score: mood_score is too small";
  if (out.beat_score.size() < static_cast<size_t>(in.paths) || out.intensity_score.size() < static_cast<size_t>(in.paths))
    return "path_score: outputs are too small";
  for (size_t i = 0; i < n; ++i) {
    if (in.seg_length[i] < 0 || in.seg_offset[i] < 0 ||
        static_cast<size_t>(in.seg_offset[i]) + in.seg_length[i] > in.stop.size())
      return "path_score: segment " + std::to_string(i) + " lies outside the feature timeline";
  }
  return {};
}

}  // namespace dg::compute
