// Vulkan backend: every kernel of kernels.h as a compute shader (SPIR-V embedded at build time),
// the FFT through VkFFT. Inputs and outputs larger than the storage-buffer limit are split into
// blocks; each block is one recorded command buffer, timed with timestamps.
#include <algorithm>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "compute/backend.h"
#include "host/util/error.h"
#include "compute/vulkan/context.h"
#include "compute/vulkan/fp_state.h"
#include "shaders/push_constants.h"
#include "compute/vulkan/vkfft_plan.h"
#include "onset.spv.h"
#include "path_score.spv.h"
#include "power_spectrum.spv.h"
#include "similarity.spv.h"
#include "stft_frames.spv.h"
#include "tile_maxima.spv.h"

namespace dg::compute {
namespace {


// A call that breaks a kernel's contract is a bug of the caller: an internal error.
template <class In, class Out>
void check_valid(const In& in, const Out& out) {
  if (auto e = validate(in, out); !e.empty()) throw internal_error(e);
}

uint32_t groups(uint64_t n, uint32_t per) { return static_cast<uint32_t>((n + per - 1) / per); }

template <size_t N>
std::span<const uint32_t> spirv(const uint32_t (&code)[N]) {
  return {code, N};
}

class VulkanBackend final : public Backend {
 public:
  explicit VulkanBackend(const BackendOptions& o) {
    vk::FpStateGuard fp;
    instance_ = std::make_shared<vk::Instance>(o.validation);
    int index = o.device;
    if (index < 0) {
      index = auto_pick(instance_->devices());
      if (index < 0) index = 0;  // no hardware GPU: the first device (lavapipe here)
    }
    ctx_ = std::make_unique<vk::Context>(instance_, index);
    limit_ = ctx_->info().max_storage_buffer_range;
    if (o.max_buffer_bytes) limit_ = std::min<uint64_t>(limit_, o.max_buffer_bytes);
  }
  ~VulkanBackend() override {
    vk::FpStateGuard fp;
    spectrogram_ws_ = SpectrogramWorkspace{};  // the plan and buffers go before the device
    tile_ws_ = TileWorkspace{};
    pipelines_.clear();
  }

  std::string name() const override { return "vulkan"; }
  std::string device_name() const override { return ctx_->info().name; }
  // Fewer, larger dispatches; one queue, so one call at a time.
  BackendTraits traits() const override { return {1024, false, true}; }

  void similarity(const SimilarityInput& in, SimilarityOutput& out) override {
    vk::FpStateGuard fp;
    check_valid(in, out);
    if (in.rows_x == 0 || in.rows_y == 0) return;
    auto& pipe = pipeline("similarity", spirv(spv_similarity), 3, sizeof(shaders::SimilarityPush), {16, 16, 16});
    const uint64_t row_bytes = static_cast<uint64_t>(in.dim) * 4;
    if (row_bytes > limit_) throw device_error("Vulkan: one descriptor row exceeds the storage-buffer limit");
    int64_t bx = std::min<int64_t>(in.rows_x, static_cast<int64_t>(limit_ / row_bytes));
    int64_t by = std::min<int64_t>(in.rows_y, static_cast<int64_t>(limit_ / row_bytes));
    by = std::min<int64_t>(by, static_cast<int64_t>(limit_ / 4 / bx));
    if (by < 1) {
      by = 1;
      bx = std::min<int64_t>(bx, static_cast<int64_t>(limit_ / 4));
    }
    vk::Buffer xb(*ctx_, bx * row_bytes), yb(*ctx_, by * row_bytes), sb(*ctx_, static_cast<uint64_t>(bx) * by * 4);
    vk::Recorder rec(*ctx_);
    double seconds = 0;
    for (int64_t x0 = 0; x0 < in.rows_x; x0 += bx) {
      const int64_t nx = std::min(bx, in.rows_x - x0);
      std::memcpy(xb.data(), in.x.data() + x0 * in.dim, nx * row_bytes);
      for (int64_t y0 = 0; y0 < in.rows_y; y0 += by) {
        const int64_t ny = std::min(by, in.rows_y - y0);
        std::memcpy(yb.data(), in.y.data() + y0 * in.dim, ny * row_bytes);
        const shaders::SimilarityPush push{static_cast<uint32_t>(nx), static_cast<uint32_t>(ny), static_cast<uint32_t>(in.dim)};
        const vk::Buffer* bufs[] = {&xb, &yb, &sb};
        pipe.reset_sets();
        rec.begin();
        rec.dispatch(pipe, bufs, &push, groups(ny, 64), groups(nx, 64));
        seconds += rec.run();
        const float* s = sb.as<float>();
        for (int64_t r = 0; r < nx; ++r)
          std::memcpy(out.s.data() + (x0 + r) * in.rows_y + y0, s + r * ny, ny * 4);
      }
    }
    record_timing("similarity", seconds);
  }

  // Fused candidates: similarity.comp writes the tile with its halo into a device buffer,
  // tile_maxima.comp selects the candidates from it, and only those come back. Buffers are kept
  // between calls (one tile after another) and the list grows when a tile has more.
  void tile_maxima(const TileMaximaInput& in, TileMaximaOutput& out) override {
    vk::FpStateGuard fp;
    check_valid(in, out);
    out.count = 0;
    if (in.r1 <= in.r0 || in.c1 <= in.c0) return;
    const int64_t hr0 = std::max<int64_t>(0, in.r0 - 1), hc0 = std::max<int64_t>(0, in.c0 - 1);
    const int64_t hx = std::min(in.frames, in.r1 + 1) - hr0, hy = std::min(in.frames, in.c1 + 1) - hc0;
    const uint64_t row_bytes = static_cast<uint64_t>(in.dim) * 4;
    if (hx * row_bytes > limit_ || hy * row_bytes > limit_ || static_cast<uint64_t>(hx * hy) * 4 > limit_)
      throw device_error("Vulkan: a similarity tile of " + std::to_string(hx) + " x " + std::to_string(hy) +
                         " exceeds the storage-buffer limit; use a smaller --tile");
    auto& sim = pipeline("similarity", spirv(spv_similarity), 3, sizeof(shaders::SimilarityPush), {16, 16, 16});
    auto& sel = pipeline("tile_maxima", spirv(spv_tile_maxima), 6, sizeof(shaders::TileMaximaPush), {16, 16});
    TileWorkspace& ws = tile_workspace(hx * row_bytes, hy * row_bytes, static_cast<uint64_t>(hx * hy) * 4, hx, hy);
    std::memcpy(ws.x->data(), in.x.data(), hx * row_bytes);
    std::memcpy(ws.y->data(), in.y.data(), hy * row_bytes);
    std::memcpy(ws.clip_x->data(), in.clip_end_x.data(), hx * 4);
    std::memcpy(ws.clip_y->data(), in.clip_end_y.data(), hy * 4);
    std::memcpy(ws.row_need->data(), in.row_need.data(), (in.r1 - in.r0) * 4);
    std::memcpy(ws.col_need->data(), in.col_need.data(), (in.c1 - in.c0) * 4);
    float threshold = in.threshold;
    uint32_t threshold_bits = 0;
    std::memcpy(&threshold_bits, &threshold, 4);
    double seconds = 0;
    for (;;) {
      ws.out->as<uint32_t>()[0] = 0;  // count
      ws.out->as<uint32_t>()[1] = 0;  // best_key: below every float's
      const shaders::SimilarityPush spush{static_cast<uint32_t>(hx), static_cast<uint32_t>(hy), static_cast<uint32_t>(in.dim)};
      const shaders::TileMaximaPush mpush{static_cast<uint32_t>(in.frames), static_cast<uint32_t>(in.r0),
                                          static_cast<uint32_t>(in.r1), static_cast<uint32_t>(in.c0),
                                          static_cast<uint32_t>(in.c1), static_cast<uint32_t>(hr0),
                                          static_cast<uint32_t>(hc0), static_cast<uint32_t>(hy),
                                          static_cast<uint32_t>(std::max(in.gap, 0)), threshold_bits,
                                          static_cast<uint32_t>(ws.capacity)};
      const vk::Buffer* sbufs[] = {ws.x.get(), ws.y.get(), ws.s.get()};
      const vk::Buffer* mbufs[] = {ws.s.get(), ws.clip_x.get(), ws.clip_y.get(), ws.row_need.get(), ws.col_need.get(), ws.out.get()};
      sim.reset_sets();
      sel.reset_sets();
      vk::Recorder rec(*ctx_);
      rec.begin();
      rec.dispatch(sim, sbufs, &spush, groups(hy, 64), groups(hx, 64));
      rec.barrier();
      rec.dispatch(sel, mbufs, &mpush, groups(in.c1 - in.c0, 16), groups(in.r1 - in.r0, 16));
      seconds += rec.run();
      const uint32_t count = *ws.out->as<uint32_t>();
      if (count <= ws.capacity) {
        const auto* m = reinterpret_cast<const TileMaximum*>(ws.out->as<uint32_t>() + 4);
        std::vector<TileMaximum> got(m, m + count);
        std::sort(got.begin(), got.end(), [](const TileMaximum& a, const TileMaximum& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
        std::copy_n(got.begin(), std::min<size_t>(got.size(), out.maxima.size()), out.maxima.begin());
        out.count = count;
        const uint32_t key = ws.out->as<uint32_t>()[1];
        const uint32_t bits = key & 0x80000000u ? key & 0x7fffffffu : ~key;
        std::memcpy(&out.best_similarity, &bits, 4);
        if (key == 0) out.best_similarity = -std::numeric_limits<float>::infinity();
        break;
      }
      grow_tile_list(ws, count);  // more candidates than room: again with room for all
    }
    record_timing("tile_maxima", seconds);
  }

  void spectrogram(const SpectrogramInput& in, SpectrogramOutput& out) override {
    vk::FpStateGuard fp;
    check_valid(in, out);
    if (in.frames == 0) return;
    const uint32_t nfft = in.nfft, bins = nfft / 2 + 1;
    const uint64_t frame_bytes = (nfft + 2) * 4ull;
    int64_t chunk = std::min<int64_t>(in.frames, static_cast<int64_t>(limit_ / frame_bytes));
    chunk = std::min<int64_t>(chunk, static_cast<int64_t>((limit_ / 4 - nfft) / in.hop));
    if (chunk < 1) throw device_error("Vulkan: an FFT frame exceeds the storage-buffer limit");
    auto& frames_pipe = pipeline("stft_frames", spirv(spv_stft_frames), 2, sizeof(shaders::StftFramesPush), {256});
    auto& power_pipe = pipeline("power_spectrum", spirv(spv_power_spectrum), 2, sizeof(shaders::PowerSpectrumPush), {256});
    const uint64_t samples = in.signal.size();
    const uint64_t sig_span = std::min<uint64_t>(samples, static_cast<uint64_t>(chunk - 1) * in.hop + nfft);
    SpectrogramWorkspace& ws = spectrogram_workspace(nfft, chunk, sig_span * 4);
    const vk::Buffer &sig = *ws.sig, &work = *ws.work, &power = *ws.power;
    vk::FftPlan& plan = *ws.plan;
    vk::Recorder rec(*ctx_);
    double seconds = 0;
    for (int64_t f0 = 0; f0 < in.frames; f0 += chunk) {
      const int64_t nf = std::min(chunk, in.frames - f0);
      const uint64_t s0 = static_cast<uint64_t>(f0) * in.hop;
      const uint64_t ns = std::min<uint64_t>(samples - s0, sig_span);
      std::memcpy(sig.data(), in.signal.data() + s0, ns * 4);
      const shaders::StftFramesPush fpush{nfft, static_cast<uint32_t>(in.hop), static_cast<uint32_t>(nf),
                                          static_cast<uint32_t>(f0), static_cast<uint32_t>(std::min<uint64_t>(samples, s0 + ns)),
                                          static_cast<uint32_t>(s0)};
      const shaders::PowerSpectrumPush ppush{nfft, static_cast<uint32_t>(nf)};
      const vk::Buffer* fb[] = {&sig, &work};
      const vk::Buffer* pb[] = {&work, &power};
      frames_pipe.reset_sets();
      power_pipe.reset_sets();
      VkCommandBuffer cmd = rec.begin();
      rec.dispatch(frames_pipe, fb, &fpush, groups(nfft + 2, 256), static_cast<uint32_t>(nf));
      rec.barrier();
      plan.record_forward(cmd);
      rec.barrier();
      rec.dispatch(power_pipe, pb, &ppush, groups(bins, 256), static_cast<uint32_t>(nf));
      seconds += rec.run();
      std::memcpy(out.power.data() + f0 * bins, power.data(), nf * bins * 4ull);
    }
    record_timing("spectrogram", seconds);
  }

  void onset(const OnsetInput& in, OnsetOutput& out) override {
    vk::FpStateGuard fp;
    check_valid(in, out);
    if (in.frames == 0) return;
    auto& pipe = pipeline("onset", spirv(spv_onset), 3, sizeof(shaders::OnsetPush), {64});
    const uint64_t row_bytes = static_cast<uint64_t>(in.bins) * 4;
    int64_t rows = std::min<int64_t>(in.frames + 2, static_cast<int64_t>(limit_ / row_bytes));
    if (rows < 3) throw device_error("Vulkan: three spectrogram rows exceed the storage-buffer limit");
    const int64_t step = rows - 2;  // output rows per block; one halo row each side
    const bool write_d = !out.d.empty();
    vk::Buffer pbuf(*ctx_, rows * row_bytes), dbuf(*ctx_, write_d ? step * row_bytes : 4), tbuf(*ctx_, step * 4);
    vk::Recorder rec(*ctx_);
    double seconds = 0;
    for (int64_t t0 = 0; t0 < in.frames; t0 += step) {
      const int64_t nt = std::min(step, in.frames - t0);
      const int64_t first_row = std::max<int64_t>(0, t0 - 1);
      const int64_t last_row = std::min<int64_t>(in.frames, t0 + nt + 1);  // exclusive
      std::memcpy(pbuf.data(), in.power.data() + first_row * in.bins, (last_row - first_row) * row_bytes);
      const shaders::OnsetPush push{static_cast<uint32_t>(in.bins), write_d ? 1u : 0u, static_cast<uint32_t>(first_row),
                                    static_cast<uint32_t>(in.frames), static_cast<uint32_t>(t0 - first_row),
                                    static_cast<uint32_t>(nt)};
      const vk::Buffer* bufs[] = {&pbuf, &dbuf, &tbuf};
      pipe.reset_sets();
      rec.begin();
      rec.dispatch(pipe, bufs, &push, groups(nt, 64));
      seconds += rec.run();
      std::memcpy(out.total.data() + t0, tbuf.data(), nt * 4);
      if (write_d) std::memcpy(out.d.data() + t0 * in.bins, dbuf.data(), nt * row_bytes);
    }
    record_timing("onset", seconds);
  }

  void path_score(const PathScoreInput& in, PathScoreOutput& out) override {
    vk::FpStateGuard fp;
    check_valid(in, out);
    if (in.paths == 0) return;
    auto& pipe = pipeline("path_score", spirv(spv_path_score), 9, sizeof(shaders::PathScorePush), {64});
    const size_t nseg = static_cast<size_t>(in.paths) * in.max_segments;
    if (in.stop.size() * 4 > limit_ || nseg * 4 > limit_)
      throw device_error("Vulkan: the path-scoring inputs exceed the storage-buffer limit; use --backend cpu");
    vk::Buffer stop(*ctx_, in.stop.size() * 4), inten(*ctx_, in.intensity.size() * 4), off(*ctx_, nseg * 4),
        len(*ctx_, nseg * 4), music(*ctx_, in.window * 12ull), scores(*ctx_, in.paths * 20ull);
    const bool with_reuse = !in.reuse.empty();
    vk::Buffer reuse(*ctx_, with_reuse ? in.reuse.size() * 4 : 4);
    if (with_reuse) std::memcpy(reuse.data(), in.reuse.data(), in.reuse.size() * 4);
    const bool with_mood = !in.energy.empty();
    vk::Buffer energy(*ctx_, with_mood ? in.energy.size() * 4 : 4);
    if (with_mood) {
      std::memcpy(energy.data(), in.energy.data(), in.energy.size() * 4);
      std::memcpy(music.as<float>() + 2 * in.window, in.music_energy.data(), in.window * 4ull);
    }
    const bool with_skate = !in.skate.empty();
    vk::Buffer skate(*ctx_, with_skate ? in.skate.size() * 4 : 4);
    if (with_skate) std::memcpy(skate.data(), in.skate.data(), in.skate.size() * 4);
    std::memcpy(stop.data(), in.stop.data(), in.stop.size() * 4);
    std::memcpy(inten.data(), in.intensity.data(), in.intensity.size() * 4);
    std::memcpy(off.data(), in.seg_offset.data(), nseg * 4);
    std::memcpy(len.data(), in.seg_length.data(), nseg * 4);
    std::memcpy(music.data(), in.music_beat.data(), in.window * 4ull);
    std::memcpy(music.as<float>() + in.window, in.music_intensity.data(), in.window * 4ull);
    const shaders::PathScorePush push{static_cast<uint32_t>(in.paths), static_cast<uint32_t>(in.max_segments),
                                      static_cast<uint32_t>(in.window), with_reuse ? 1u : 0u, with_mood ? 1u : 0u,
                                      with_skate ? 1u : 0u};
    const vk::Buffer* bufs[] = {&stop, &inten, &off, &len, &music, &scores, &reuse, &energy, &skate};
    vk::Recorder rec(*ctx_);
    pipe.reset_sets();
    rec.begin();
    rec.dispatch(pipe, bufs, &push, groups(in.paths, 64));
    record_timing("path_score", rec.run());
    std::memcpy(out.beat_score.data(), scores.data(), in.paths * 4ull);
    std::memcpy(out.intensity_score.data(), scores.as<float>() + in.paths, in.paths * 4ull);
    if (with_reuse) std::memcpy(out.reuse_score.data(), scores.as<float>() + 2 * in.paths, in.paths * 4ull);
    if (with_mood) std::memcpy(out.mood_score.data(), scores.as<float>() + 3 * in.paths, in.paths * 4ull);
    if (with_skate) std::memcpy(out.skate_score.data(), scores.as<float>() + 4 * in.paths, in.paths * 4ull);
  }

 private:
  vk::Pipeline& pipeline(const char* name, std::span<const uint32_t> code, uint32_t bindings, uint32_t push,
                         std::vector<uint32_t> spec) {
    auto it = pipelines_.find(name);
    if (it != pipelines_.end()) return *it->second;
    auto p = std::make_unique<vk::Pipeline>(*ctx_, code, bindings, push, std::move(spec), name);
    return *pipelines_.emplace(name, std::move(p)).first->second;
  }
  // The fused candidates' buffers, kept from tile to tile and grown when a tile needs more.
  struct TileWorkspace {
    std::unique_ptr<vk::Buffer> x, y, s, clip_x, clip_y, row_need, col_need, out;
    uint32_t capacity = 0;  // candidates the list holds
  };
  static void ensure(std::unique_ptr<vk::Buffer>& b, const vk::Context& ctx, uint64_t bytes) {
    if (!b || b->bytes() < bytes) b = std::make_unique<vk::Buffer>(ctx, std::max<uint64_t>(bytes, 16));
  }
  TileWorkspace& tile_workspace(uint64_t x_bytes, uint64_t y_bytes, uint64_t s_bytes, int64_t hx, int64_t hy) {
    TileWorkspace& ws = tile_ws_;
    ensure(ws.x, *ctx_, x_bytes);
    ensure(ws.y, *ctx_, y_bytes);
    ensure(ws.s, *ctx_, s_bytes);
    ensure(ws.clip_x, *ctx_, hx * 4);
    ensure(ws.clip_y, *ctx_, hy * 4);
    ensure(ws.row_need, *ctx_, hx * 4);
    ensure(ws.col_need, *ctx_, hy * 4);
    if (!ws.out) grow_tile_list(ws, 4 * static_cast<uint32_t>(std::max(hx, hy)));
    return ws;
  }
  void grow_tile_list(TileWorkspace& ws, uint32_t candidates) {
    const uint64_t most = (limit_ - 16) / sizeof(TileMaximum);
    if (candidates > most) throw device_error("Vulkan: a tile's candidates exceed the storage-buffer limit; use a smaller --tile");
    ws.capacity = static_cast<uint32_t>(std::min<uint64_t>(most, std::max<uint64_t>(candidates, 2ull * ws.capacity)));
    ws.out = std::make_unique<vk::Buffer>(*ctx_, 16 + static_cast<uint64_t>(ws.capacity) * sizeof(TileMaximum));
  }

  // The spectrogram's buffers and its VkFFT plan (bound to the work buffer), kept from call to call
  // and grown only when a call needs more: the streaming analysis calls once per block, and a plan
  // costs far more to create (VkFFT compiles its shaders) than a block costs to transform. A plan
  // for more frames than a call has transforms stale frames too; only the call's are read back.
  struct SpectrogramWorkspace {
    uint32_t nfft = 0;
    int64_t frames = 0;
    uint64_t signal_bytes = 0;
    std::unique_ptr<vk::Buffer> sig, work, power;
    std::unique_ptr<vk::FftPlan> plan;
    int plans_made = 0;
  };
  SpectrogramWorkspace& spectrogram_workspace(uint32_t nfft, int64_t frames, uint64_t signal_bytes) {
    SpectrogramWorkspace& ws = spectrogram_ws_;
    if (ws.plan && ws.nfft == nfft && ws.frames >= frames && ws.signal_bytes >= signal_bytes) return ws;
    ws.plan.reset();
    ws.frames = std::max(frames, ws.nfft == nfft ? ws.frames : 0);
    ws.nfft = nfft;
    ws.signal_bytes = std::max(signal_bytes, ws.signal_bytes);
    ws.sig = std::make_unique<vk::Buffer>(*ctx_, ws.signal_bytes);
    ws.work = std::make_unique<vk::Buffer>(*ctx_, ws.frames * (nfft + 2) * 4ull);
    ws.power = std::make_unique<vk::Buffer>(*ctx_, ws.frames * (nfft / 2 + 1) * 4ull);
    ws.plan = std::make_unique<vk::FftPlan>(*ctx_, nfft, static_cast<uint32_t>(ws.frames), *ws.work);
    ++ws.plans_made;
    return ws;
  }

  std::shared_ptr<vk::Instance> instance_;
  std::unique_ptr<vk::Context> ctx_;
  std::map<std::string, std::unique_ptr<vk::Pipeline>> pipelines_;
  SpectrogramWorkspace spectrogram_ws_;
  TileWorkspace tile_ws_;
  uint64_t limit_ = 0;
};

}  // namespace

std::unique_ptr<Backend> make_vulkan_backend(const BackendOptions& options) {
  return std::make_unique<VulkanBackend>(options);
}

}  // namespace dg::compute
