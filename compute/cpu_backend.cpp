// CPU backend: the reference semantics of every kernel and the fast path on machines without a
// GPU. GEMM through Eigen (OpenMP-parallel), FFT through Eigen's FFT module (kissfft).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <unsupported/Eigen/FFT>
#include <mutex>
#include <vector>

#include "compute/backend.h"
#include "host/util/error.h"
#include "host/util/stopwatch.h"

namespace dg::compute {

void Backend::record_timing(const std::string& kernel, double seconds) {
  static std::mutex m;  // kernels may run on several threads at once (graph tiles)
  std::lock_guard<std::mutex> lock(m);
  for (auto& t : timings_)
    if (t.kernel == kernel) {
      t.seconds = seconds;
      return;
    }
  timings_.push_back({kernel, seconds});
}

namespace {


// A call that breaks a kernel's contract is a bug of the caller: an internal error.
template <class In, class Out>
void check_valid(const In& in, const Out& out) {
  if (auto e = validate(in, out); !e.empty()) throw internal_error(e);
}

class CpuBackend final : public Backend {
 public:
  std::string name() const override { return "cpu"; }
  std::string device_name() const override { return "CPU (Eigen GEMM, Eigen FFT)"; }
  // 768: as fast as 512 and about 20% ahead of 1024, whose 4 MB tiles leave the cache before
  // they are scanned. Each call is independent: threads may call at once.
  BackendTraits traits() const override { return {768, true}; }

  void similarity(const SimilarityInput& in, SimilarityOutput& out) override {
    check_valid(in, out);
    const Stopwatch watch;
    using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<const RowMat> x(in.x.data(), in.rows_x, in.dim);
    Eigen::Map<const RowMat> y(in.y.data(), in.rows_y, in.dim);
    Eigen::Map<RowMat> s(out.s.data(), in.rows_x, in.rows_y);
    s.noalias() = x * y.transpose();
    record_timing("similarity", watch.seconds());
  }

  // The tile's similarities with their halo, then the selection rule (kernels.h). The graph build
  // on the CPU uses its own AVX-512 prefiltered scan instead; this is the reference the fused
  // device kernel is checked against.
  void tile_maxima(const TileMaximaInput& in, TileMaximaOutput& out) override {
    check_valid(in, out);
    const Stopwatch watch;
    const int64_t hx = std::min(in.frames, in.r1 + 1) - std::max<int64_t>(0, in.r0 - 1);
    const int64_t hy = std::min(in.frames, in.c1 + 1) - std::max<int64_t>(0, in.c0 - 1);
    std::vector<float> s(static_cast<size_t>(hx * hy));
    using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<const RowMat> x(in.x.data(), hx, in.dim);
    Eigen::Map<const RowMat> y(in.y.data(), hy, in.dim);
    Eigen::Map<RowMat>(s.data(), hx, hy).noalias() = x * y.transpose();
    select_tile_maxima(in, s.data(), out);
    record_timing("tile_maxima", watch.seconds());
  }

  void spectrogram(const SpectrogramInput& in, SpectrogramOutput& out) override {
    check_valid(in, out);
    const Stopwatch watch;
    const int n = in.nfft, bins = n / 2 + 1;
    std::vector<float> window(n);
    for (int i = 0; i < n; ++i) window[i] = 0.5f - 0.5f * std::cos(2.0f * std::numbers::pi_v<float> * i / n);
    const int64_t samples = static_cast<int64_t>(in.signal.size());
#pragma omp parallel
    {
      Eigen::FFT<float> fft;
      fft.SetFlag(Eigen::FFT<float>::HalfSpectrum);
      std::vector<float> frame(n);
      std::vector<std::complex<float>> spec(n);
#pragma omp for schedule(static)
      for (int64_t t = 0; t < in.frames; ++t) {
        const int64_t start = t * in.hop;
        for (int i = 0; i < n; ++i) {
          const int64_t k = start + i;
          frame[i] = k < samples ? in.signal[k] * window[i] : 0.0f;
        }
        fft.fwd(spec, frame);
        float* row = out.power.data() + t * bins;
        for (int k = 0; k < bins; ++k) row[k] = std::norm(spec[k]);
      }
    }
    record_timing("spectrogram", watch.seconds());
  }

  void onset(const OnsetInput& in, OnsetOutput& out) override {
    check_valid(in, out);
    const Stopwatch watch;
    const int64_t T = in.frames;
    const int F = in.bins;
    const float* p = in.power.data();
#pragma omp parallel for schedule(static)
    for (int64_t t = 0; t < T; ++t) {
      float total = 0.0f;
      float* drow = out.d.empty() ? nullptr : out.d.data() + t * F;
      if (t == 0 || t == T - 1) {
        if (drow) std::fill(drow, drow + F, 0.0f);
        out.total[t] = 0.0f;
        continue;
      }
      const float* prev = p + (t - 1) * F;
      const float* cur = p + t * F;
      const float* next = p + (t + 1) * F;
      for (int f = 0; f < F; ++f) {
        float pp = prev[f];
        if (f > 0) pp = std::max(pp, prev[f - 1]);
        if (f + 1 < F) pp = std::max(pp, prev[f + 1]);
        const float lo = std::min(cur[f], next[f]);
        const float hi = std::max(cur[f], next[f]);
        const float v = lo >= pp ? hi - pp : 0.0f;
        if (drow) drow[f] = v;
        total += v;
      }
      out.total[t] = total;
    }
    record_timing("onset", watch.seconds());
  }

  void path_score(const PathScoreInput& in, PathScoreOutput& out) override {
    check_valid(in, out);
    const Stopwatch watch;
#pragma omp parallel for schedule(static)
    for (int p = 0; p < in.paths; ++p) {
      float beat = 0.0f, inten = 0.0f, reuse = 0.0f, mood = 0.0f, skate = 0.0f;
      const bool with_reuse = !in.reuse.empty(), with_mood = !in.energy.empty(), with_skate = !in.skate.empty();
      int tau = 0;
      for (int j = 0; j < in.max_segments && tau < in.window; ++j) {
        const int32_t off = in.seg_offset[static_cast<size_t>(p) * in.max_segments + j];
        const int32_t len = in.seg_length[static_cast<size_t>(p) * in.max_segments + j];
        for (int32_t k = 0; k < len && tau < in.window; ++k, ++tau) {
          beat += in.stop[off + k] * in.music_beat[tau];
          inten += in.intensity[off + k] * in.music_intensity[tau];
          if (with_mood) mood += std::abs(in.energy[off + k] - in.music_energy[tau]);
          if (with_reuse) reuse += in.reuse[off + k];
          if (with_skate) skate += in.skate[off + k];
        }
      }
      out.beat_score[p] = beat;
      out.intensity_score[p] = inten;
      if (with_reuse) out.reuse_score[p] = reuse;
      if (with_mood) out.mood_score[p] = mood;
      if (with_skate) out.skate_score[p] = skate;
    }
    record_timing("path_score", watch.seconds());
  }
};

}  // namespace

std::unique_ptr<Backend> make_cpu_backend() { return std::make_unique<CpuBackend>(); }

}  // namespace dg::compute
