#include "compute/conformance.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "host/util/interrupt.h"


namespace dg::compute {
namespace {

// |s - s_ref| <= tol * |x_i| |y_j|: float GEMM's rounding error grows like D * eps * |x||y|
// (Cauchy-Schwarz); D = 128 gives 7.6e-6, so 1e-5 holds for the descriptor sizes we use.
constexpr double kSimilarityTol = 1e-5;
// Power error relative to the frame's total power (Parseval): FFT error ~ log2(n) * eps.
constexpr double kSpectrogramTol = 1e-5;
// Same inputs, same comparisons and summation order on both sides: only contraction differs.
constexpr double kOnsetTol = 1e-5;
constexpr double kPathScoreTol = 1e-5;
// Fused candidates: the two candidate sets must be equal except for pairs within
// kSimilarityTol * |x_i||y_j| of a tie (with the threshold, the admission bar or a neighbour),
// where float rounding may fall either way; the error is the number of other differences.
constexpr double kTileMaximaTol = 0;

// The comparisons below call the backends on blocks of rows or frames, and poll the interrupt
// between calls: one call on lavapipe cannot be stopped, and whole inputs in one call kept Ctrl-C
// waiting for 0.8 s (1.9 s in the sanitizer build on a loaded machine).
constexpr int64_t kCompareRows = 256, kCompareFrames = 1024;

// Rows of x against all of y, kCompareRows rows per call, against a float64 reference.
double similarity_error(Backend& b, const std::vector<float>& x, int64_t nx, const std::vector<float>& y, int64_t ny,
                        int dim) {
  std::vector<double> nyr(ny);
  for (int64_t j = 0; j < ny; ++j) {
    double a = 0;
    for (int k = 0; k < dim; ++k) a += double(y[j * dim + k]) * y[j * dim + k];
    nyr[j] = std::sqrt(a);
  }
  double worst = 0;
  std::vector<float> s;
  for (int64_t i0 = 0; i0 < nx; i0 += kCompareRows) {
    throw_if_interrupted();
    const int64_t rows = std::min(kCompareRows, nx - i0);
    s.assign(rows * ny, 0.0f);
    SimilarityInput in{std::span<const float>(x.data() + i0 * dim, rows * dim), rows, y, ny, dim};
    SimilarityOutput out{s};
    b.similarity(in, out);
    throw_if_interrupted();
    for (int64_t i = 0; i < rows; ++i) {
      const float* xi = x.data() + (i0 + i) * dim;
      double a = 0;
      for (int k = 0; k < dim; ++k) a += double(xi[k]) * xi[k];
      const double nxi = std::sqrt(a);
      for (int64_t j = 0; j < ny; ++j) {
        double ref = 0;
        for (int k = 0; k < dim; ++k) ref += double(xi[k]) * y[j * dim + k];
        const double scale = std::max(1e-30, nxi * nyr[j]);
        worst = std::max(worst, std::abs(s[i * ny + j] - ref) / scale);
      }
    }
  }
  return worst;
}

// The spectrogram of frames [t0, t0 + frames) of `signal` on both backends.
double spectrogram_block_error(Backend& a, Backend& b, const std::vector<float>& signal, int nfft, int hop, int64_t t0,
                               int64_t frames, std::vector<float>& pa) {
  const int bins = nfft / 2 + 1;
  pa.assign(frames * bins, 0.0f);
  std::vector<float> pb(frames * bins);
  const std::span<const float> samples(signal.data() + t0 * hop, (frames - 1) * hop + nfft);
  SpectrogramInput in{samples, nfft, hop, frames};
  SpectrogramOutput oa{pa}, ob{pb};
  a.spectrogram(in, oa);
  b.spectrogram(in, ob);
  // The scale is the largest total power among the frame and its two neighbours: VkFFT may
  // transform two real frames as one complex sequence, so a silent frame beside a loud one gets
  // rounding error of the loud one's size (seen: 6e-16 in a silent frame of the demo song).
  std::vector<double> total(frames, 0.0);
  for (int64_t t = 0; t < frames; ++t)
    for (int k = 0; k < bins; ++k) total[t] += pa[t * bins + k];
  double worst = 0;
  for (int64_t t = 0; t < frames; ++t) {
    double scale = total[t];
    if (t > 0) scale = std::max(scale, total[t - 1]);
    if (t + 1 < frames) scale = std::max(scale, total[t + 1]);
    scale = std::max(scale, 1e-30);
    for (int k = 0; k < bins; ++k) worst = std::max(worst, std::abs(double(pa[t * bins + k]) - pb[t * bins + k]) / scale);
  }
  return worst;
}

double onset_error(Backend& a, Backend& b, const std::vector<float>& power, int64_t frames, int bins) {
  std::vector<float> da(frames * bins), db(frames * bins), ta(frames), tb(frames);
  OnsetInput in{power, frames, bins};
  OnsetOutput oa{da, ta}, ob{db, tb};
  a.onset(in, oa);
  b.onset(in, ob);
  double worst = 0;
  for (int64_t t = 0; t < frames; ++t) {
    double scale = 1e-20;
    for (int f = 0; f < bins; ++f) scale += std::abs(da[t * bins + f]);
    worst = std::max(worst, std::abs(double(ta[t]) - tb[t]) / scale);
    for (int f = 0; f < bins; ++f)
      worst = std::max(worst, std::abs(double(da[t * bins + f]) - db[t * bins + f]) / scale);
  }
  return worst;
}

struct SpectralErrors {
  double spectrogram = 0, onset = 0;
};

// The spectrogram of `signal` block by block, and the onset of each block's reference power. The
// onset reads frames t-1..t+1 and sets a block's first and last to zero, so blocks overlap by two
// frames and every frame of the song but its ends is an inner frame of some block.
SpectralErrors spectral_error(Backend& a, Backend& b, const std::vector<float>& signal, int nfft, int hop) {
  const int64_t frames = spectrogram_frames(signal.size(), nfft, hop);
  SpectralErrors e;
  std::vector<float> power;
  for (int64_t t0 = 0; t0 < frames; t0 += kCompareFrames - 2) {
    throw_if_interrupted();
    const int64_t n = std::min(kCompareFrames, frames - t0);
    e.spectrogram = std::max(e.spectrogram, spectrogram_block_error(a, b, signal, nfft, hop, t0, n, power));
    throw_if_interrupted();
    e.onset = std::max(e.onset, onset_error(a, b, power, n, nfft / 2 + 1));
  }
  return e;
}

}  // namespace

double path_score_error(Backend& a, Backend& b, const PathScoreInput& in) {
  std::vector<float> ba(in.paths), ia(in.paths), ra(in.paths), la(in.paths), ka(in.paths), bb(in.paths), ib(in.paths),
      rb(in.paths), lb(in.paths), kb(in.paths);
  PathScoreOutput oa{ba, ia, ra, la, ka}, ob{bb, ib, rb, lb, kb};
  a.path_score(in, oa);
  b.path_score(in, ob);
  double worst = 0;
  for (int p = 0; p < in.paths; ++p) {
    // scale: the sum of |terms| of each score.
    double sb = 1e-20, si = 1e-20, sr = 1e-20, sm = 1e-20, sk = 1e-20;
    int tau = 0;
    for (int j = 0; j < in.max_segments && tau < in.window; ++j) {
      const int off = in.seg_offset[p * in.max_segments + j], len = in.seg_length[p * in.max_segments + j];
      for (int k = 0; k < len && tau < in.window; ++k, ++tau) {
        sb += std::abs(in.stop[off + k] * in.music_beat[tau]);
        si += std::abs(in.intensity[off + k] * in.music_intensity[tau]);
        if (!in.energy.empty()) sm += std::abs(in.energy[off + k]) + std::abs(in.music_energy[tau]);
        if (!in.reuse.empty()) sr += std::abs(in.reuse[off + k]);
        if (!in.skate.empty()) sk += std::abs(in.skate[off + k]);
      }
    }
    worst = std::max({worst, std::abs(double(ba[p]) - bb[p]) / sb, std::abs(double(ia[p]) - ib[p]) / si});
    if (!in.energy.empty()) worst = std::max(worst, std::abs(double(la[p]) - lb[p]) / sm);
    if (!in.reuse.empty()) worst = std::max(worst, std::abs(double(ra[p]) - rb[p]) / sr);
    if (!in.skate.empty()) worst = std::max(worst, std::abs(double(ka[p]) - kb[p]) / sk);
  }
  return worst;
}

namespace {

// A similarity tile's candidates on both backends; the differences a near-tie does not explain.
struct TileCase {
  std::vector<float> desc;  // all frames, row-major
  int dim = 0;
  std::vector<int32_t> clip_end;
  int64_t r0 = 0, r1 = 0, c0 = 0, c1 = 0;
  std::vector<float> row_need, col_need;
  float threshold = 0;
  int gap = 0;
};

// Returns the unexplained differences; adds the reference's candidates to `compared`.
double tile_maxima_error(Backend& a, Backend& b, const TileCase& t, int64_t& compared) {
  const int64_t n = static_cast<int64_t>(t.clip_end.size());
  const int64_t hr0 = std::max<int64_t>(0, t.r0 - 1), hr1 = std::min(n, t.r1 + 1);
  const int64_t hc0 = std::max<int64_t>(0, t.c0 - 1), hc1 = std::min(n, t.c1 + 1);
  TileMaximaInput in;
  in.x = std::span<const float>(t.desc.data() + hr0 * t.dim, (hr1 - hr0) * t.dim);
  in.y = std::span<const float>(t.desc.data() + hc0 * t.dim, (hc1 - hc0) * t.dim);
  in.dim = t.dim;
  in.frames = n;
  in.r0 = t.r0, in.r1 = t.r1, in.c0 = t.c0, in.c1 = t.c1;
  in.clip_end_x = std::span<const int32_t>(t.clip_end.data() + hr0, hr1 - hr0);
  in.clip_end_y = std::span<const int32_t>(t.clip_end.data() + hc0, hc1 - hc0);
  in.row_need = t.row_need;
  in.col_need = t.col_need;
  in.threshold = t.threshold;
  in.gap = t.gap;
  float best_a = 0, best_b = 0;
  auto run = [&](Backend& be, float& best) {
    std::vector<TileMaximum> m(static_cast<size_t>((t.r1 - t.r0) * (t.c1 - t.c0)) + 1);
    TileMaximaOutput out{m};
    be.tile_maxima(in, out);
    m.resize(static_cast<size_t>(std::min<int64_t>(out.count, static_cast<int64_t>(m.size()))));
    best = out.best_similarity;
    return m;
  };
  const auto ma = run(a, best_a);
  throw_if_interrupted();
  const auto mb = run(b, best_b);
  compared += static_cast<int64_t>(ma.size());
  auto dot = [&](int64_t i, int64_t j) {
    double s = 0;
    for (int k = 0; k < t.dim; ++k) s += double(t.desc[i * t.dim + k]) * t.desc[j * t.dim + k];
    return s;
  };
  auto norm = [&](int64_t i) { return std::sqrt(dot(i, i)); };
  // A pair found by one side only is explained when its similarity lies within the tolerance of
  // the threshold, its bar, or one of its neighbours.
  auto near_tie = [&](const TileMaximum& m) {
    const int64_t i = m.i, j = m.j;
    const double v = dot(i, j), tol = kSimilarityTol * std::max(1e-30, norm(i) * norm(j)) * 4;
    const double need = std::min(t.row_need[i - t.r0], t.col_need[j - t.c0]);
    if (std::abs(v - t.threshold) <= tol || std::abs(v - need) <= tol) return true;
    for (int64_t di = -1; di <= 1; ++di)
      for (int64_t dj = -1; dj <= 1; ++dj) {
        const int64_t a2 = i + di, b2 = j + dj;
        if ((di || dj) && a2 >= 0 && a2 < n && b2 >= 0 && b2 < n && std::abs(dot(a2, b2) - v) <= tol) return true;
      }
    return false;
  };
  auto key = [](const TileMaximum& m) { return (uint64_t(m.i) << 32) | m.j; };
  double largest = 0;  // the largest |x||y| of the tile bounds the best similarity's rounding
  for (int64_t i = t.r0; i < t.r1; ++i) largest = std::max(largest, norm(i));
  double largest_y = 0;
  for (int64_t j = t.c0; j < t.c1; ++j) largest_y = std::max(largest_y, norm(j));
  double unexplained = std::isinf(best_a) && std::isinf(best_b) ? 0.0
                       : std::abs(double(best_a) - best_b) > kSimilarityTol * largest * largest_y;
  size_t p = 0, q = 0;
  while (p < ma.size() || q < mb.size()) {
    if (q == mb.size() || (p < ma.size() && key(ma[p]) < key(mb[q]))) unexplained += !near_tie(ma[p++]);
    else if (p == ma.size() || key(mb[q]) < key(ma[p])) unexplained += !near_tie(mb[q++]);
    else {
      const double tol = kSimilarityTol * std::max(1e-30, norm(ma[p].i) * norm(ma[p].j));
      unexplained += std::abs(double(ma[p].similarity) - mb[q].similarity) > 2 * tol;
      ++p, ++q;
    }
  }
  return unexplained;
}

// The random cases draw from one generator, in a fixed order: the same seed, the same cases.
struct RandomCases {
  explicit RandomCases(unsigned seed) : rng(seed) {}
  std::vector<float> vec(size_t n) {
    std::vector<float> v(n);
    for (auto& x : v) x = normal(rng);
    return v;
  }
  std::mt19937 rng;
  std::normal_distribution<float> normal{0.0f, 1.0f};
};

// Similarity: random shapes, including sizes that are not multiples of the 64x64 tile.
ConformanceRow random_similarity(Backend& reference, Backend& candidate, RandomCases& rc, bool quick) {
  ConformanceRow r{"similarity", "random", 0, 0, kSimilarityTol, "|s-ref| / (|x_i||y_j|) vs float64"};
  struct Shape { int64_t nx, ny; int d; };
  std::vector<Shape> shapes = {{1, 1, 1}, {7, 5, 3}, {64, 64, 16}, {65, 63, 17}, {130, 97, 102}, {200, 301, 96}};
  if (!quick) shapes.push_back({513, 1031, 128});
  for (auto s : shapes) {
    throw_if_interrupted();
    auto x = rc.vec(s.nx * s.d), y = rc.vec(s.ny * s.d);
    r.max_error = std::max({r.max_error, similarity_error(reference, x, s.nx, y, s.ny, s.d),
                            similarity_error(candidate, x, s.nx, y, s.ny, s.d)});
    ++r.cases;
  }
  return r;
}

// Fused candidates: random descriptors made smooth along time (so that local maxima are as sparse
// as in motion), random clip lengths, tiles on and off the diagonal whose sides are not multiples
// of the 16 x 16 workgroup, and admission bars that are unset, low or high.
ConformanceRow random_tile_maxima(Backend& reference, Backend& candidate, RandomCases& rc, bool quick) {
  ConformanceRow r{"tile_maxima", "random", 0, 0, kTileMaximaTol, "differences not within 1e-5|x||y| of a tie"};
  TileCase t;
  const int64_t n = quick ? 420 : 1300;
  t.dim = 24;
  const auto raw = rc.vec(static_cast<size_t>(n * t.dim));
  t.desc.assign(raw.size(), 0.0f);
  for (int64_t f = 0; f < n; ++f)  // a running mean over 9 frames
    for (int k = 0; k < t.dim; ++k) {
      double s = 0;
      for (int64_t g = std::max<int64_t>(0, f - 4); g <= std::min(n - 1, f + 4); ++g) s += raw[g * t.dim + k];
      t.desc[f * t.dim + k] = static_cast<float>(s / 3);
    }
  std::uniform_int_distribution<int> len(15, 90);
  for (int64_t f = 0; f < n;) {
    const int64_t end = std::min<int64_t>(n, f + len(rc.rng));
    for (; f < end; ++f) t.clip_end.push_back(static_cast<int32_t>(end));
  }
  struct Tile { int64_t r0, r1, c0, c1; };
  const std::vector<Tile> tiles = {{0, 37, 0, 53}, {37, 100, 90, 203}, {n - 50, n, n - 50, n}, {0, 1, 0, n}, {100, 250, 120, 400}};
  std::uniform_real_distribution<float> u(0, 1);
  int64_t compared = 0;
  for (const Tile& tile : tiles) {
    for (int bars = 0; bars < 3; ++bars) {
      throw_if_interrupted();
      t.r0 = tile.r0, t.r1 = tile.r1, t.c0 = tile.c0, t.c1 = tile.c1;
      t.threshold = 2.0f;
      t.gap = 1 + 7 * bars;
      auto bar = [&] { return bars == 0 ? -INFINITY : bars == 1 ? (u(rc.rng) < 0.5f ? -INFINITY : 2.5f) : 3.0f + 2 * u(rc.rng); };
      t.row_need.clear(), t.col_need.clear();
      for (int64_t i = t.r0; i < t.r1; ++i) t.row_need.push_back(std::max(t.threshold, bar()));
      for (int64_t j = t.c0; j < t.c1; ++j) t.col_need.push_back(std::max(t.threshold, bar()));
      r.max_error = std::max(r.max_error, tile_maxima_error(reference, candidate, t, compared));
      ++r.cases;
    }
  }
  r.inputs += " (" + std::to_string(compared) + " candidates)";
  return r;
}

// Spectrogram and onset: random signals, the onset of their spectrograms, and random power.
void random_spectral(Backend& reference, Backend& candidate, RandomCases& rc, bool quick, std::vector<ConformanceRow>& rows) {
  ConformanceRow sp{"spectrogram", "random", 0, 0, kSpectrogramTol, "|P-P_ref| / power of frames t-1..t+1"};
  ConformanceRow on{"onset", "random", 0, 0, kOnsetTol, "|d-d_ref| / sum|d_ref| per frame"};
  for (int nfft : {256, 1024, 2048}) {
    throw_if_interrupted();
    auto sig = rc.vec(quick ? 20000 : 60000);
    const SpectralErrors e = spectral_error(reference, candidate, sig, nfft, nfft / 8 + 3);
    sp.max_error = std::max(sp.max_error, e.spectrogram);
    ++sp.cases;
    on.max_error = std::max(on.max_error, e.onset);
    ++on.cases;
    const int bins = nfft / 2 + 1;
    const int64_t frames = 97;
    auto power = rc.vec(frames * bins);
    for (auto& p : power) p = p * p;
    on.max_error = std::max(on.max_error, onset_error(reference, candidate, power, frames, bins));
    ++on.cases;
  }
  rows.push_back(sp);
  rows.push_back(on);
}

// Path scoring: random feature timeline and random segment lists.
ConformanceRow random_path_score(Backend& reference, Backend& candidate, RandomCases& rc) {
  ConformanceRow r{"path_score", "random", 0, 0, kPathScoreTol, "|score-ref| / sum|terms|"};
  for (int c = 0; c < 3; ++c) {
    throw_if_interrupted();
    const int timeline = 5000, paths = 1000 + 37 * c, maxseg = 6, window = 90;
    auto stop = rc.vec(timeline), inten = rc.vec(timeline);
    auto beat = rc.vec(window), mint = rc.vec(window);
    std::vector<int32_t> off(paths * maxseg), len(paths * maxseg);
    std::uniform_int_distribution<int> seglen(0, 40), start(0, timeline - 41);
    for (size_t i = 0; i < off.size(); ++i) {
      off[i] = start(rc.rng);
      len[i] = seglen(rc.rng);
    }
    // Every other case carries a reuse penalty (non-negative, as the synthesis makes it).
    std::vector<float> reuse;
    if (c % 2 == 0) {
      reuse = rc.vec(timeline);
      for (auto& v : reuse) v = std::abs(v);
    }
    // And every case but the second the mood term.
    std::vector<float> energy, menergy;
    if (c != 1) energy = rc.vec(timeline), menergy = rc.vec(window);
    // And the first and last the feet's skate (non-negative, h/s).
    std::vector<float> skate;
    if (c != 1) {
      skate = rc.vec(timeline);
      for (auto& v : skate) v = std::abs(v);
    }
    PathScoreInput in{stop, inten, off, len, paths, maxseg, window, beat, mint, reuse, energy, menergy, skate};
    r.max_error = std::max(r.max_error, path_score_error(reference, candidate, in));
    ++r.cases;
  }
  return r;
}

// One real input: its song through spectrogram and onset, its clips through similarity, its
// synthesis batch through path scoring.
void real_rows(Backend& reference, Backend& candidate, const RealInput& real, bool quick, std::vector<ConformanceRow>& rows) {
  throw_if_interrupted();
  if (!real.signal.empty()) {
    const SpectralErrors e = spectral_error(reference, candidate, real.signal, real.nfft, real.hop);
    rows.push_back({"spectrogram", real.name, 1, e.spectrogram, kSpectrogramTol, "|P-P_ref| / power of frames t-1..t+1"});
    rows.push_back({"onset", real.name, 1, e.onset, kOnsetTol, "|d-d_ref| / sum|d_ref| per frame"});
  }
  if (!real.descriptors.empty()) {
    throw_if_interrupted();
    ConformanceRow r{"similarity", real.name, 1, 0, kSimilarityTol, "|s-ref| / (|x_i||y_j|) vs float64"};
    const int64_t n = std::min<int64_t>(real.descriptor_rows, quick ? 300 : 1500);
    std::vector<float> x(real.descriptors.begin(), real.descriptors.begin() + n * real.descriptor_dim);
    r.max_error = std::max(similarity_error(reference, x, n, x, n, real.descriptor_dim),
                           similarity_error(candidate, x, n, x, n, real.descriptor_dim));
    rows.push_back(r);
  }
  if (!real.descriptors.empty() && real.clip_end.size() == static_cast<size_t>(real.descriptor_rows)) {
    // The graph build's own threshold and tiles of its Vulkan side, on the real clips.
    ConformanceRow r{"tile_maxima", real.name, 0, 0, kTileMaximaTol, "differences not within 1e-5|x||y| of a tie"};
    TileCase t;
    t.dim = real.descriptor_dim;
    t.desc = real.descriptors;
    t.clip_end = real.clip_end;
    t.threshold = 16.0f;
    t.gap = 30;
    const int64_t n = real.descriptor_rows, side = quick ? 300 : 1024;
    int64_t compared = 0;
    // The first row tiles, each with its diagonal tile and the one right of it, as the build visits them.
    for (int64_t r0 = 0; r0 < n && r0 < (quick ? 2 : 6) * side; r0 += side)
      for (int64_t c0 = r0; c0 < n && c0 <= r0 + side; c0 += side) {
        throw_if_interrupted();
        t.r0 = r0, t.r1 = std::min(n, r0 + side), t.c0 = c0, t.c1 = std::min(n, c0 + side);
        t.row_need.assign(static_cast<size_t>(t.r1 - t.r0), t.threshold);
        t.col_need.assign(static_cast<size_t>(t.c1 - t.c0), t.threshold);
        r.max_error = std::max(r.max_error, tile_maxima_error(reference, candidate, t, compared));
        ++r.cases;
      }
    r.inputs += " (" + std::to_string(compared) + " candidates)";
    rows.push_back(r);
  }
  if (real.paths.paths > 0) {
    throw_if_interrupted();
    ConformanceRow r{"path_score", real.name, 1, 0, kPathScoreTol, "|score-ref| / sum|terms|"};
    r.max_error = path_score_error(reference, candidate, real.paths_input());
    rows.push_back(r);
  }
}

}  // namespace

std::vector<ConformanceRow> run_conformance(Backend& reference, Backend& candidate, const ConformanceOptions& opt,
                                            const std::vector<RealInput>& real_inputs) {
  std::vector<ConformanceRow> rows;
  RandomCases rc(opt.seed);
  rows.push_back(random_similarity(reference, candidate, rc, opt.quick));
  random_spectral(reference, candidate, rc, opt.quick, rows);
  rows.push_back(random_path_score(reference, candidate, rc));
  rows.push_back(random_tile_maxima(reference, candidate, rc, opt.quick));
  for (auto& real : real_inputs) real_rows(reference, candidate, real, opt.quick, rows);
  return rows;
}

std::string format_conformance(const std::vector<ConformanceRow>& rows) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-12s %-34s %5s %11s %9s  %s\n", "kernel", "inputs", "cases", "max error", "tolerance",
                "result");
  out += line;
  for (auto& r : rows) {
    std::snprintf(line, sizeof line, "%-12s %-34s %5d %11.3g %9.1g  %s   (%s)\n", r.kernel.c_str(), r.inputs.c_str(), r.cases,
                  r.max_error, r.tolerance, r.pass() ? "pass" : "FAIL", r.tolerance_doc.c_str());
    out += line;
  }
  return out;
}

}  // namespace dg::compute
