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

double similarity_error(Backend& b, const std::vector<float>& x, int64_t nx, const std::vector<float>& y, int64_t ny,
                        int dim) {
  std::vector<float> s(nx * ny);
  SimilarityInput in{x, nx, y, ny, dim};
  SimilarityOutput out{s};
  b.similarity(in, out);
  std::vector<double> nxr(nx), nyr(ny);
  for (int64_t i = 0; i < nx; ++i) {
    double a = 0;
    for (int k = 0; k < dim; ++k) a += double(x[i * dim + k]) * x[i * dim + k];
    nxr[i] = std::sqrt(a);
  }
  for (int64_t j = 0; j < ny; ++j) {
    double a = 0;
    for (int k = 0; k < dim; ++k) a += double(y[j * dim + k]) * y[j * dim + k];
    nyr[j] = std::sqrt(a);
  }
  double worst = 0;
  for (int64_t i = 0; i < nx; ++i)
    for (int64_t j = 0; j < ny; ++j) {
      double ref = 0;
      for (int k = 0; k < dim; ++k) ref += double(x[i * dim + k]) * y[j * dim + k];
      const double scale = std::max(1e-30, nxr[i] * nyr[j]);
      worst = std::max(worst, std::abs(s[i * ny + j] - ref) / scale);
    }
  return worst;
}

double spectrogram_error(Backend& a, Backend& b, const std::vector<float>& signal, int nfft, int hop) {
  const int64_t frames = spectrogram_frames(signal.size(), nfft, hop);
  const int bins = nfft / 2 + 1;
  std::vector<float> pa(frames * bins), pb(frames * bins);
  SpectrogramInput in{signal, nfft, hop, frames};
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

}  // namespace

double path_score_error(Backend& a, Backend& b, const PathScoreInput& in) {
  std::vector<float> ba(in.paths), ia(in.paths), ra(in.paths), la(in.paths), bb(in.paths), ib(in.paths), rb(in.paths),
      lb(in.paths);
  PathScoreOutput oa{ba, ia, ra, la}, ob{bb, ib, rb, lb};
  a.path_score(in, oa);
  b.path_score(in, ob);
  double worst = 0;
  for (int p = 0; p < in.paths; ++p) {
    // scale: the sum of |terms| of each score.
    double sb = 1e-20, si = 1e-20, sr = 1e-20, sm = 1e-20;
    int tau = 0;
    for (int j = 0; j < in.max_segments && tau < in.window; ++j) {
      const int off = in.seg_offset[p * in.max_segments + j], len = in.seg_length[p * in.max_segments + j];
      for (int k = 0; k < len && tau < in.window; ++k, ++tau) {
        sb += std::abs(in.stop[off + k] * in.music_beat[tau]);
        si += std::abs(in.intensity[off + k] * in.music_intensity[tau]);
        if (!in.energy.empty()) sm += std::abs(in.energy[off + k]) + std::abs(in.music_energy[tau]);
        if (!in.reuse.empty()) sr += std::abs(in.reuse[off + k]);
      }
    }
    worst = std::max({worst, std::abs(double(ba[p]) - bb[p]) / sb, std::abs(double(ia[p]) - ib[p]) / si});
    if (!in.energy.empty()) worst = std::max(worst, std::abs(double(la[p]) - lb[p]) / sm);
    if (!in.reuse.empty()) worst = std::max(worst, std::abs(double(ra[p]) - rb[p]) / sr);
  }
  return worst;
}

namespace {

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

// Spectrogram and onset: random signals and random power.
void random_spectral(Backend& reference, Backend& candidate, RandomCases& rc, bool quick, std::vector<ConformanceRow>& rows) {
  ConformanceRow sp{"spectrogram", "random", 0, 0, kSpectrogramTol, "|P-P_ref| / power of frames t-1..t+1"};
  ConformanceRow on{"onset", "random", 0, 0, kOnsetTol, "|d-d_ref| / sum|d_ref| per frame"};
  for (int nfft : {256, 1024, 2048}) {
    throw_if_interrupted();
    auto sig = rc.vec(quick ? 20000 : 60000);
    sp.max_error = std::max(sp.max_error, spectrogram_error(reference, candidate, sig, nfft, nfft / 8 + 3));
    ++sp.cases;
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
    PathScoreInput in{stop, inten, off, len, paths, maxseg, window, beat, mint, reuse, energy, menergy};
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
    ConformanceRow sp{"spectrogram", real.name, 1, 0, kSpectrogramTol, "|P-P_ref| / power of frames t-1..t+1"};
    sp.max_error = spectrogram_error(reference, candidate, real.signal, real.nfft, real.hop);
    rows.push_back(sp);
    ConformanceRow on{"onset", real.name, 1, 0, kOnsetTol, "|d-d_ref| / sum|d_ref| per frame"};
    const int bins = real.nfft / 2 + 1;
    const int64_t frames = spectrogram_frames(real.signal.size(), real.nfft, real.hop);
    std::vector<float> power(frames * bins);
    SpectrogramInput in{real.signal, real.nfft, real.hop, frames};
    SpectrogramOutput out{power};
    reference.spectrogram(in, out);
    on.max_error = onset_error(reference, candidate, power, frames, bins);
    rows.push_back(on);
  }
  if (!real.descriptors.empty()) {
    ConformanceRow r{"similarity", real.name, 1, 0, kSimilarityTol, "|s-ref| / (|x_i||y_j|) vs float64"};
    const int64_t n = std::min<int64_t>(real.descriptor_rows, quick ? 300 : 1500);
    std::vector<float> x(real.descriptors.begin(), real.descriptors.begin() + n * real.descriptor_dim);
    r.max_error = std::max(similarity_error(reference, x, n, x, n, real.descriptor_dim),
                           similarity_error(candidate, x, n, x, n, real.descriptor_dim));
    rows.push_back(r);
  }
  if (real.paths.paths > 0) {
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
