#include "compute/kernels.h"

#include <algorithm>
#include <limits>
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

std::string validate(const TileMaximaInput& in, const TileMaximaOutput&) {
  if (in.dim <= 0) return "tile_maxima: dim must be positive";
  if (in.r0 < 0 || in.r1 < in.r0 || in.c0 < 0 || in.c1 < in.c0 || in.r1 > in.frames || in.c1 > in.frames)
    return "tile_maxima: the tile lies outside the library";
  const int64_t hx = std::min(in.frames, in.r1 + 1) - std::max<int64_t>(0, in.r0 - 1);
  const int64_t hy = std::min(in.frames, in.c1 + 1) - std::max<int64_t>(0, in.c0 - 1);
  if (in.x.size() < static_cast<size_t>(hx * in.dim) || in.y.size() < static_cast<size_t>(hy * in.dim))
    return "tile_maxima: x or y is smaller than the tile with its halo";
  if (in.clip_end_x.size() < static_cast<size_t>(hx) || in.clip_end_y.size() < static_cast<size_t>(hy))
    return "tile_maxima: clip_end is smaller than the tile with its halo";
  if (in.row_need.size() < static_cast<size_t>(in.r1 - in.r0) || in.col_need.size() < static_cast<size_t>(in.c1 - in.c0))
    return "tile_maxima: row_need or col_need is smaller than the tile";
  if (in.frames > static_cast<int64_t>(UINT32_MAX)) return "tile_maxima: frame indices must fit 32 bits";
  return {};
}

void select_tile_maxima(const TileMaximaInput& in, const float* s, TileMaximaOutput& out) {
  const int64_t n = in.frames, hr0 = std::max<int64_t>(0, in.r0 - 1), hc0 = std::max<int64_t>(0, in.c0 - 1);
  const int64_t cols = std::min(n, in.c1 + 1) - hc0;
  auto cx = [&](int64_t f) { return in.clip_end_x[f - hr0]; };
  auto cy = [&](int64_t f) { return in.clip_end_y[f - hc0]; };
  auto at = [&](int64_t i, int64_t j) { return s[(i - hr0) * cols + (j - hc0)]; };
  out.count = 0;
  out.best_similarity = -std::numeric_limits<float>::infinity();
  for (int64_t i = in.r0; i < in.r1; ++i) {
    int64_t j0 = std::max(in.c0, i + 1);
    if (cx(i) > i + 1) j0 = std::max(j0, std::min<int64_t>(i + std::max(in.gap, 1), cx(i)));
    const bool up_ok = i > 0 && cx(i - 1) == cx(i), dn_ok = i + 1 < n && cx(i + 1) == cx(i);
    const float row_need = in.row_need[i - in.r0];
    for (int64_t j = j0; j < in.c1; ++j) {
      const float v = at(i, j);
      out.best_similarity = std::max(out.best_similarity, v);
      if (!(v >= in.threshold) || !(v >= std::min(row_need, in.col_need[j - in.c0]))) continue;
      const bool l_ok = j > 0 && cy(j - 1) == cy(j), r_ok = j + 1 < n && cy(j + 1) == cy(j);
      if ((l_ok && at(i, j - 1) >= v) || (r_ok && at(i, j + 1) > v)) continue;
      if (up_ok && (at(i - 1, j) >= v || (l_ok && at(i - 1, j - 1) >= v) || (r_ok && at(i - 1, j + 1) >= v))) continue;
      if (dn_ok && (at(i + 1, j) > v || (l_ok && at(i + 1, j - 1) > v) || (r_ok && at(i + 1, j + 1) > v))) continue;
      if (out.count < static_cast<int64_t>(out.maxima.size()))
        out.maxima[out.count] = {static_cast<uint32_t>(i), static_cast<uint32_t>(j), v};
      ++out.count;
    }
  }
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
  if (!in.skate.empty() && in.skate.size() != in.stop.size()) return "path_score: skate and stop differ in length";
  if (!in.skate.empty() && out.skate_score.size() < static_cast<size_t>(in.paths)) return "path_score: skate_score is too small";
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
