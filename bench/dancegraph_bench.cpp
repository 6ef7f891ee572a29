// Kernel benchmarks. Every rate is printed beside a peer measured in the same run, with the
// ratio: similarity (CPU backend, Vulkan backend) vs OpenBLAS sgemm; spectrogram (CPU FFT,
// VkFFT) vs FFTW; long: dancegraph beats and dance on a 10-minute and a 3-hour song, time per minute and
// peak memory side by side. Usage: dancegraph-bench [similarity|spectrogram|render|graph|e2e|long|mpi|all] [--n N] [--vulkan-n N] [--frames N] [--clips DIR] [--song FILE] [--tile N] [--reps N] [--long-minutes M]
#include <cblas.h>
#include <fftw3.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/util/child_process.h"
#include "host/util/error.h"
#include "host/io/audio.h"
#include "host/pipeline/dance_pipeline.h"
#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/motion/motion.h"
#include "host/graph/candidates.h"
#include "host/graph/descriptors.h"
#include "host/dist/mpi_share.h"
#include "host/synth/pose_sequence.h"
#include "render/rasterizer.h"
#include "render/video.h"
#include <filesystem>

namespace {

using Clock = std::chrono::steady_clock;

// Best of `reps` runs after one warm-up, in seconds.
double best_time(int reps, const std::function<void()>& f) {
  f();
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

std::vector<float> random_vec(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(0, 1);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

void bench_similarity(int64_t n, int64_t vulkan_n, int dim) {
  std::printf("== similarity S = X * Y^T, D = %d\n", dim);
  auto x = random_vec(n * dim, 1), y = random_vec(n * dim, 2);
  std::vector<float> s(n * n);
  const double flops = 2.0 * n * n * dim;
  const int reps = n >= 8192 ? 3 : 5;
  const double t_blas = best_time(reps, [&] {
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, n, dim, 1.0f, x.data(), dim, y.data(), dim, 0.0f, s.data(), n);
  });
  auto cpu = dg::compute::make_cpu_backend();
  dg::compute::SimilarityInput in{x, n, y, n, dim};
  dg::compute::SimilarityOutput out{s};
  const double t_cpu = best_time(reps, [&] { cpu->similarity(in, out); });
  std::printf("N = %lld: OpenBLAS sgemm %.1f GFLOP/s, CPU backend %.1f GFLOP/s, ratio CPU/OpenBLAS = %.2f\n",
              (long long)n, flops / t_blas * 1e-9, flops / t_cpu * 1e-9, t_blas / t_cpu);
  if (vulkan_n <= 0) return;
  try {
    dg::compute::BackendOptions o;
    o.choice = dg::compute::BackendChoice::Vulkan;
    auto vkb = dg::compute::make_vulkan_backend(o);
    const int64_t m = std::min(n, vulkan_n);
    const double f2 = 2.0 * m * m * dim;
    dg::compute::SimilarityInput vin{x, m, y, m, dim};
    std::vector<float> s2(m * m);
    dg::compute::SimilarityOutput vout{s2};
    const double t_vk = best_time(2, [&] { vkb->similarity(vin, vout); });
    const double t_cpu_m = best_time(3, [&] { cpu->similarity(vin, vout); });
    double device_s = 0;
    for (auto& t : vkb->timings())
      if (t.kernel == "similarity") device_s = t.seconds;
    std::printf("N = %lld on %s: Vulkan %.2f GFLOP/s wall (%.2f by timestamps), CPU %.1f GFLOP/s, ratio Vulkan/CPU = %.3f\n",
                (long long)m, vkb->device_name().c_str(), f2 / t_vk * 1e-9, device_s > 0 ? f2 / device_s * 1e-9 : 0.0,
                f2 / t_cpu_m * 1e-9, t_cpu_m / t_vk);
  } catch (const dg::Error& e) {
    std::printf("Vulkan: skipped (%s)\n", e.what());
  }
}

void bench_spectrogram(double seconds) {
  const int sr = 22050, nfft = 2048, hop = 128;
  std::printf("== spectrogram of %.0f s at %d Hz, nfft %d, hop %d\n", seconds, sr, nfft, hop);
  auto sig = random_vec(static_cast<size_t>(seconds * sr), 3);
  const int64_t frames = dg::compute::spectrogram_frames(sig.size(), nfft, hop);
  const int bins = nfft / 2 + 1;
  std::vector<float> power(frames * bins);

  // FFTW: many-r2c over the windowed frames, measured plan, one thread.
  std::vector<float> frames_buf(frames * nfft);
  fftwf_complex* spec = fftwf_alloc_complex(frames * bins);
  int nn[] = {nfft};
  fftwf_plan plan = fftwf_plan_many_dft_r2c(1, nn, frames, frames_buf.data(), nullptr, 1, nfft, spec, nullptr, 1, bins,
                                            FFTW_MEASURE);
  std::vector<float> window(nfft);
  for (int i = 0; i < nfft; ++i) window[i] = 0.5f - 0.5f * std::cos(2.0f * float(M_PI) * i / nfft);
  const double t_fftw = best_time(5, [&] {
    for (int64_t t = 0; t < frames; ++t)
      for (int i = 0; i < nfft; ++i) frames_buf[t * nfft + i] = sig[t * hop + i] * window[i];
    fftwf_execute(plan);
    for (int64_t k = 0; k < frames * bins; ++k) power[k] = spec[k][0] * spec[k][0] + spec[k][1] * spec[k][1];
  });
  fftwf_destroy_plan(plan);
  fftwf_free(spec);

  auto cpu = dg::compute::make_cpu_backend();
  dg::compute::SpectrogramInput in{sig, nfft, hop, frames};
  dg::compute::SpectrogramOutput out{power};
  const double t_cpu = best_time(5, [&] { cpu->spectrogram(in, out); });
  std::printf("FFTW (1 thread) %.1f ms, CPU backend (Eigen FFT, all cores) %.1f ms, ratio FFTW/CPU = %.2f\n", t_fftw * 1e3,
              t_cpu * 1e3, t_fftw / t_cpu);
  try {
    dg::compute::BackendOptions o;
    o.choice = dg::compute::BackendChoice::Vulkan;
    auto t0 = Clock::now();
    auto vkb = dg::compute::make_vulkan_backend(o);
    vkb->spectrogram(in, out);
    const double first = std::chrono::duration<double>(Clock::now() - t0).count();
    const double t_vk = best_time(3, [&] { vkb->spectrogram(in, out); });
    std::printf("VkFFT on %s %.1f ms (first call incl. init %.0f ms), ratio FFTW/VkFFT = %.2f\n", vkb->device_name().c_str(),
                t_vk * 1e3, first * 1e3, t_fftw / t_vk);
  } catch (const dg::Error& e) {
    std::printf("Vulkan: skipped (%s)\n", e.what());
  }
}

// The demo dance's poses (no rendering), to feed the render and encode benchmarks.
std::vector<dg::OutputFrame> demo_frames(dg::compute::Backend& cpu, std::vector<float>* audio) {
  using namespace dg;
  auto song = assets::make_demo_song();
  const std::string wav = (std::filesystem::temp_directory_path() / "dancegraph-bench-demo.wav").string();
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  MusicParams mp;
  auto mono = decode_audio(wav, mp.sample_rate, 1);
  if (audio) *audio = decode_audio(wav, 0, 0).samples;
  std::remove(wav.c_str());
  MusicFeatures mf = analyze_music(mono.samples, mp, cpu, "demo");
  MotionParams mop;
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, mop));
  MotionGraph g = build_motion_graph(std::move(lib), GraphParams{}, mop, cpu, {});
  Choreography ch = synthesize(g, mf, SynthParams{}, cpu);
  return pose_sequence(g, ch);
}

void bench_render() {
  using namespace dg;
  auto cpu = compute::make_cpu_backend();
  const auto frames = joint_positions(demo_frames(*cpu, nullptr));
  RenderOptions ro;
  Rasterizer raster(ro);
  const CameraPath cam = plan_camera(frames, ro);
  const double floor_y = floor_height(frames);
  const size_t bytes = size_t(ro.width) * ro.height * 3;
  const size_t n = std::min<size_t>(frames.size(), 600);
  std::vector<unsigned char> rgb(bytes);
  std::vector<std::vector<unsigned char>> keep;
  auto t0 = Clock::now();
  for (size_t i = 0; i < n; ++i) {
    raster.render(frames[i], cam.eye[i], cam.target[i], cam.vertical_fov, floor_y, rgb.data());
    if (keep.size() < 60) keep.push_back(rgb);
  }
  const double t_render = std::chrono::duration<double>(Clock::now() - t0).count();
  // The encoder alone on the same dance (libx264 veryfast, CRF 20, with colour conversion): its
  // first 60 frames cycled, so that consecutive frames differ as in the dance (repeating each kept
  // frame ten times, as this once did, let x264 code nine in ten as empty P-frames: 147-186 fps
  // against about 100 on real motion).
  VideoOptions vo;
  const std::string mp4 = (std::filesystem::temp_directory_path() / "dancegraph-bench.mp4").string();
  t0 = Clock::now();
  {
    VideoWriter w(mp4, vo, nullptr);
    for (size_t i = 0; i < n; ++i) w.add_frame(keep[i % keep.size()].data());
    w.finish();
  }
  const double t_encode = std::chrono::duration<double>(Clock::now() - t0).count();
  std::remove(mp4.c_str());
  std::printf("== render 1280x720, %zu frames of the demo dance\n", n);
  std::printf("CPU rasterizer %.1f fps, libx264 veryfast encoder alone %.1f fps, ratio render/encode = %.2f\n",
              n / t_render, n / t_encode, t_encode / t_render);
}

// The motion graph at database scale: a library of `frames` frames made by repeating the real
// clips of `clips_dir` with small perturbations (5 mm of noise per joint), built on the CPU
// backend. Prints build time, peak memory, and the similarity pass against a bare OpenBLAS
// sgemm over the same tiles.
// A library of `frames` frames made by repeating the real clips of `clips_dir` with small
// perturbations (5 mm of noise per joint); the demo clips where the folder is missing.
dg::MotionLibrary synthetic_library(const std::string& clips_dir, int64_t frames, bool quiet = false) {
  using namespace dg;
  MotionParams mp;
  std::vector<MotionClip> real;
  if (!clips_dir.empty() && std::filesystem::exists(clips_dir)) {
    for (auto& f : find_bvh_files({clips_dir})) real.push_back(load_motion_clip(f, mp));
  } else {
    if (!quiet) std::printf("graph: %s not found; using the demo clips\n", clips_dir.c_str());
    for (auto& c : assets::make_demo_motion_library()) real.push_back(make_motion_clip(c.bvh, c.name, 0, mp));
  }
  MotionLibrary lib;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.005);
  int64_t total = 0;
  for (size_t i = 0; total < frames; ++i) {
    MotionClip c = real[i % real.size()];
    c.skeleton.motion.clear();
    if (i >= real.size())
      for (auto& p : c.poses)
        for (auto& j : p) j += glm::dvec3(noise(rng), noise(rng), noise(rng));
    if (total + static_cast<int64_t>(c.size()) > frames) c.poses.resize(frames - total);
    if (c.poses.size() < 4) break;
    derive_from_poses(c, mp);
    total += c.size();
    lib.clips.push_back(std::move(c));
  }
  lib.index();
  return lib;
}

// `backend` "vulkan" builds on the best Vulkan device (the fused candidate kernel); the peer stays
// OpenBLAS on the CPU.
void bench_graph(const std::string& clips_dir, int64_t frames, int tile, int reps, const std::string& backend) {
  using namespace dg;
  MotionParams mp;
  MotionLibrary lib = synthetic_library(clips_dir, frames);
  const long rss_before = dg::high_water_kb();
  compute::BackendOptions o;
  o.choice = compute::parse_backend_choice(backend);
  const std::unique_ptr<compute::Backend> owned = compute::make_backend(o);
  compute::Backend& build_backend = *owned;
  GraphParams gp;
  if (tile > 0) gp.tile = tile;
  if (const char* th = std::getenv("DG_BENCH_THRESHOLD")) {
    // The tiled pass alone at another threshold (e.g. one no pair reaches: the GEMM and the scan).
    gp.threshold = std::atof(th);
    auto t1 = Clock::now();
    auto c = similarity_candidates(lib, gp, mp.fps, build_backend);
    std::printf("similarity pass at threshold %g: %.2f s, %zu candidates\n", gp.threshold,
                std::chrono::duration<double>(Clock::now() - t1).count(), c.size());
    return;
  }
  auto t0 = Clock::now();
  MotionGraph g = build_motion_graph(std::move(lib), gp, mp, build_backend, {});
  const double t_build = std::chrono::duration<double>(Clock::now() - t0).count();
  const long rss = dg::high_water_kb();
  // The peer: bare OpenBLAS sgemm over the same tile shapes, timed on a sample of tiles and
  // scaled up, run two ways (OpenBLAS threading one tile at a time; one single-threaded tile
  // per thread, as the pass runs them); the faster is the peer. This machine's speed drifts by
  // 10-20% over seconds, so the pass and the peers are timed in turn `reps` times and each
  // keeps its best.
  const int64_t n = g.library.frames();
  const int64_t B = gp.tile_side(build_backend.traits()), nb = (n + B - 1) / B;
  const auto desc = pose_descriptors(g.library, gp.alpha);
  const int64_t tiles = nb * (nb + 1) / 2;
  const int64_t sample = std::min<int64_t>(tiles, 256);
  auto sgemm_tile = [&](int64_t t, std::vector<float>& s) {
    const int64_t r = (t * 7919) % nb, c = (t * 104729) % nb;
    const int64_t rows = std::min<int64_t>(B + 2, n - r * B), cols = std::min<int64_t>(B + 2, n - c * B);
    if (rows <= 0 || cols <= 0) return;
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, rows, cols, kDescriptorDim, 1.0f, desc.data() + r * B * kDescriptorDim,
                kDescriptorDim, desc.data() + c * B * kDescriptorDim, kDescriptorDim, 0.0f, s.data(), cols);
  };
  const int blas_threads = openblas_get_num_threads();
  double t_pass = g.stats.seconds_similarity, t_threaded = 1e30, t_per_thread = 1e30;
  std::vector<float> s((B + 2) * (B + 2));
  for (int rep = 0; rep < reps; ++rep) {
    if (rep > 0) {
      t0 = Clock::now();
      similarity_candidates(g.library, gp, mp.fps, build_backend);
      t_pass = std::min(t_pass, std::chrono::duration<double>(Clock::now() - t0).count());
    }
    t0 = Clock::now();
    for (int64_t t = 0; t < sample; ++t) sgemm_tile(t, s);
    t_threaded = std::min(t_threaded, std::chrono::duration<double>(Clock::now() - t0).count() * tiles / sample);
    openblas_set_num_threads(1);
    t0 = Clock::now();
#pragma omp parallel
    {
      std::vector<float> st((B + 2) * (B + 2));
#pragma omp for schedule(dynamic, 1)
      for (int64_t t = 0; t < sample; ++t) sgemm_tile(t, st);
    }
    t_per_thread = std::min(t_per_thread, std::chrono::duration<double>(Clock::now() - t0).count() * tiles / sample);
    openblas_set_num_threads(blas_threads);
  }
  const double t_sgemm = std::min(t_threaded, t_per_thread);
  std::printf("== graph of %lld frames (%zu clips), built on %s\n", (long long)n, g.library.clips.size(), build_backend.device_name().c_str());
  std::printf("build %.2f s (similarity %.2f s at %.1f GFLOP/s, transitions %.2f s, pruning %.2f s); peak memory %.0f MiB "
              "(%.0f MiB before the build); candidates %lld, kept %lld, component %lld frames\n",
              t_build, g.stats.seconds_similarity, g.stats.gflops, g.stats.seconds_transitions, g.stats.seconds_prune,
              rss / 1024.0, rss_before / 1024.0, (long long)g.stats.candidates, (long long)g.stats.kept,
              (long long)g.stats.component_frames);
  std::printf("best of %d: similarity + extraction %.2f s; bare OpenBLAS sgemm of the same tiles %.2f s threaded one tile "
              "at a time, %.2f s one tile per thread\n",
              reps, t_pass, t_threaded, t_per_thread);
  std::printf("similarity + extraction %.2f s vs the faster sgemm %.2f s: throughput ratio %.2f\n", t_pass, t_sgemm,
              t_sgemm / t_pass);
}

// End to end: a 60 s song (a real song looped to 60 s) danced by the cmu_05_dance_cc library to
// a 720p30 MP4, timed as a user runs it; printed with its ratio to the song's duration.
void bench_e2e(const std::string& song, const std::string& clips_dir) {
  using namespace dg;
  if (!std::filesystem::exists(song) || !std::filesystem::exists(clips_dir)) {
    std::printf("e2e: skipped (%s or %s not found)\n", song.c_str(), clips_dir.c_str());
    return;
  }
  const auto tmp = std::filesystem::temp_directory_path();
  const std::string wav = (tmp / "dancegraph-bench-60s.wav").string(), mp4 = (tmp / "dancegraph-bench-60s.mp4").string();
  Audio a = decode_audio(song, 0, 0);
  std::vector<float> looped;
  const size_t need = static_cast<size_t>(60.0 * a.sample_rate) * a.channels;
  while (looped.size() < need) looped.insert(looped.end(), a.samples.begin(), a.samples.end());
  looped.resize(need);
  write_wav(wav, looped, a.sample_rate, a.channels);
  auto t0 = Clock::now();
  auto cpu = compute::make_cpu_backend();
  DanceRequest req;
  auto lap = [](Clock::time_point& t) {
    const auto now = Clock::now();
    const double s = std::chrono::duration<double>(now - t).count();
    t = now;
    return s;
  };
  auto t = t0;
  Audio mono = decode_audio(wav, req.music.sample_rate, 1);
  req.song_name = wav;
  req.analysis_pcm = std::move(mono.samples);
  req.audio_track_path = wav;  // the muxer decodes it as it encodes: the encoder stage below includes that
  const double t_decode = lap(t);
  req.out.mp4 = mp4;
  req.quiet = true;
  MotionParams mp;
  MotionLibrary lib;
  for (auto& f : find_bvh_files({clips_dir})) lib.clips.push_back(load_motion_clip(f, mp));
  const double t_load = lap(t);  // BVH load and motion analysis
  req.graph = build_motion_graph(std::move(lib), GraphParams{}, mp, *cpu, {});
  const double t_graph = lap(t);
  DanceResult r = run_dance(req, *cpu);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& tm = r.timing;
  const double t_music = tm["music_analysis_s"].get<double>(), t_synth = tm["synthesis_s"].get<double>() + tm["poses_s"].get<double>();
  // The rasterizer alone on this dance's frames, then the encoder alone (x264 as configured, the
  // song's audio, the muxer) on as many frames: the dance's first 120 frames cycled (holding all
  // 1800 would take 5 GB; consecutive frames differ as in the dance, except at each wrap).
  const auto frames = joint_positions(r.frames);
  RenderOptions ro = req.render;
  ro.fps = r.choreo.fps;
  const Rasterizer raster(ro);
  const CameraPath cam = plan_camera(frames, ro);
  const double floor_y = floor_height(frames);
  const size_t frame_bytes = size_t(ro.width) * ro.height * 3;
  std::vector<unsigned char> rgb(frame_bytes);
  std::vector<std::vector<unsigned char>> first;
  auto te = Clock::now();
  for (size_t i = 0; i < frames.size(); ++i) {
    raster.render(frames[i], cam.eye[i], cam.target[i], cam.vertical_fov, floor_y, rgb.data());
    if (first.size() < 120) {
      const auto paused = Clock::now();
      first.push_back(rgb);
      te += Clock::now() - paused;  // the copy is not the rasterizer's
    }
  }
  const double t_raster = lap(te);
  VideoOptions vo = req.video;
  vo.width = ro.width, vo.height = ro.height, vo.fps = ro.fps;
  {
    AudioFileReader track(wav, 0, 0);
    VideoWriter w(mp4, vo, &track);
    for (size_t i = 0; i < frames.size(); ++i) w.add_frame(first[i % first.size()].data());
    w.finish();
  }
  const double t_encode = lap(te);
  const double stages = t_decode + t_load + t_graph + t_music + t_synth + t_raster + t_encode;
  std::printf("== end to end: 60 s song, %s, 1280x720 at 30 fps\n", clips_dir.c_str());
  std::printf("wall %.1f s for a 60.0 s song: ratio %.2f of the song's duration (render+encode %.1f s)\n", wall, wall / 60.0,
              tm["render_encode_s"].get<double>());
  std::printf("stages alone: decode %.1f, BVH load + motion analysis %.1f, graph %.1f, music analysis %.1f, synthesis %.1f, "
              "rasterizer %.1f, encoder %.1f (x264 + audio + mux) = %.1f s\n",
              t_decode, t_load, t_graph, t_music, t_synth, t_raster, t_encode, stages);
  std::printf("e2e wall / sum of stages alone = %.2f (target <= 1.1; < 1 where the pipeline overlaps render and encode)\n",
              wall / stages);
  std::remove(wav.c_str());
  std::remove(mp4.c_str());
}

// A real song looped to `minutes`, written as 44.1 kHz stereo 16-bit WAV block by block (a 3-hour
// file is 1.9 GB; it is never held).
void write_looped_wav(const std::string& song, double minutes, const std::string& path) {
  const dg::Audio a = dg::decode_audio(song, 44100, 2);
  std::vector<int16_t> pcm(a.samples.size());
  for (size_t i = 0; i < pcm.size(); ++i) pcm[i] = static_cast<int16_t>(std::lround(std::clamp(a.samples[i], -1.0f, 1.0f) * 32767));
  const uint64_t frames = static_cast<uint64_t>(minutes * 60 * 44100), bytes = frames * 4;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error(path + ": cannot write");
  auto u32 = [&](uint32_t v) { std::fwrite(&v, 4, 1, f); };
  auto u16 = [&](uint16_t v) { std::fwrite(&v, 2, 1, f); };
  std::fwrite("RIFF", 1, 4, f), u32(static_cast<uint32_t>(36 + bytes)), std::fwrite("WAVEfmt ", 1, 8, f), u32(16), u16(1), u16(2);
  u32(44100), u32(44100 * 4), u16(4), u16(16), std::fwrite("data", 1, 4, f), u32(static_cast<uint32_t>(bytes));
  for (uint64_t done = 0; done < frames;) {
    const uint64_t n = std::min<uint64_t>(frames - done, pcm.size() / 2);
    std::fwrite(pcm.data(), 4, n, f);
    done += n;
  }
  std::fclose(f);
}

// MPI scaling of the similarity pass (the candidates), on the library of bench_graph: the single
// process with every thread, then `mpirun -n R` of this program for R = 1, 2 with one thread per
// rank, as throughput ratios; and the cost model of the tile split for R up to 64: tiles and work
// per rank, the imbalance, what each rank holds and sends, and the time predicted for P machines
// like this one. Under mpirun (the "mpi-rank" mode) a rank runs its share and rank 0 prints its
// time.
void bench_mpi_rank(const std::string& clips_dir, int64_t frames) {
  using namespace dg;
  auto share = mpi_share_from_environment();
  MotionLibrary lib = synthetic_library(clips_dir, frames, true);
  auto cpu = compute::make_cpu_backend();
  GraphParams gp;
  MotionParams mp;
  // The ranks start the pass together (a reduction waits for all of them): a rank that made its
  // library later must not count as the pass's time.
  if (share) share->max_all(0.0);
  const auto t0 = Clock::now();
  const auto c = similarity_candidates(lib, gp, mp.fps, *cpu, {}, nullptr, share.get());
  const double t = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!share || share->rank() == 0) std::printf("mpi-rank: %d ranks, similarity %.3f s, %zu candidates\n", share ? share->size() : 1, t, c.size());
}

double run_mpi_ranks(int ranks, const std::string& clips_dir, int64_t frames) {
  const std::string cmd = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 mpirun --oversubscribe -n " +
                          std::to_string(ranks) + " /proc/" + std::to_string(::getpid()) + "/exe mpi-rank --frames " +
                          std::to_string(frames) + " --clips " + clips_dir + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  if (!f) return -1;
  char line[512];
  double t = -1;
  while (std::fgets(line, sizeof line, f)) std::sscanf(line, "mpi-rank: %*d ranks, similarity %lf s", &t);
  return ::pclose(f) == 0 ? t : -1;  // every rank must end well, not rank 0 alone
}

void bench_mpi(const std::string& clips_dir, int64_t frames) {
  using namespace dg;
  MotionLibrary lib = synthetic_library(clips_dir, frames);
  auto cpu = compute::make_cpu_backend();
  GraphParams gp;
  MotionParams mp;
  auto t0 = Clock::now();
  const auto all = similarity_candidates(lib, gp, mp.fps, *cpu);
  const double t_single = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("== MPI: the similarity pass of %lld frames (%zu candidates)\n", (long long)lib.frames(), all.size());
  std::printf("one process, %d threads: %.2f s\n", omp_get_max_threads(), t_single);
  if (std::system("command -v mpirun > /dev/null") != 0) {
    std::printf("mpirun is not installed: no scaling runs\n");
  } else {
    for (int r : {1, 2}) {
      const double t = run_mpi_ranks(r, clips_dir, frames);
      if (t <= 0) std::printf("mpirun -n %d, one thread each: FAILED (a rank did not end well)\n", r);
      else std::printf("mpirun -n %d, one thread each: %.2f s = %.2f x the one process's throughput\n", r, t, t_single / t);
    }
  }
  const int64_t B = gp.tile_side(cpu->traits());
  // A rank holds the descriptors of a band of tile rows and the columns in hand (candidates.h).
  const double desc_mb = double(std::min<int64_t>(lib.frames(), kDescriptorBlocksHeld * (B + 2))) * kDescriptorDim * 4 / 1e6;
  const double slots_mb = double(lib.frames()) * gp.candidate_factor * gp.max_out * 8 / 1e6;
  // Every rank's packed top-k together, at most: 8 bytes a candidate and 2 a frame per rank.
  const double sent_mb = (double(all.size()) * 8 + 2.0 * lib.frames()) / 1e6;
  std::printf("cost model (tile %lld): each rank holds at most %.1f MB of descriptors and %.1f MB of per-row top-k; "
              "candidates sent to rank 0 at most %.1f MB in all\n",
              (long long)B, desc_mb, slots_mb, sent_mb);
  std::printf("%6s %10s %10s %10s %14s\n", "ranks", "tiles max", "work max", "imbalance", "predicted s");
  const TileSplit one = split_tiles(lib.frames(), B, 1);
  for (int r : {1, 2, 4, 8, 16, 32, 64}) {
    const TileSplit sp = split_tiles(lib.frames(), B, r);
    const double most = *std::max_element(sp.work.begin(), sp.work.end());
    // P machines like this one: the busiest rank's share of the one-process time, plus sending the
    // candidates over 10 Gb/s Ethernet.
    const double predicted = t_single * most / one.work[0] + sent_mb / 1250.0;
    std::printf("%6d %10lld %10.1f %10.3f %14.3f\n", r, (long long)*std::max_element(sp.tiles.begin(), sp.tiles.end()), most,
                sp.imbalance, predicted);
  }
  for (int64_t n : {int64_t{100000}, int64_t{1000000}}) {
    double worst = 1;
    for (int r = 2; r <= 64; ++r) worst = std::max(worst, split_tiles(n, B, r).imbalance);
    std::printf("imbalance at %lld frames, worst over R = 2..64: %.4f\n", (long long)n, worst);
  }
}

// One dancegraph run in a child process, its standard output discarded (its summary is not the
// benchmark's output): its wall time and its own peak RSS (run_measured).
std::pair<double, double> run_child(std::vector<std::string> args) {
  args.insert(args.begin(), DG_BINARY);
  const dg::ChildRun run = dg::run_measured(args, "/dev/null");
  if (run.exit_status != 0) throw std::runtime_error("dancegraph " + args[1] + " failed");
  return {run.wall_s, run.peak_rss_mb};
}

// Long inputs: dancegraph beats, and dancegraph dance to a 360p video with the clips of
// `clips_dir`, on a 10-minute song and on a long one (3 hours by default), both a real song
// looped, 44.1 kHz stereo. Memory is flat when the long run's peak is close to the short one's;
// the targets are at most 1 GB and 0.6 s per minute of audio for beats, 2 GB for the dance.
void bench_long(const std::string& song, const std::string& clips_dir, double long_minutes) {
  if (!std::filesystem::exists(song)) {
    std::printf("long: skipped (%s not found)\n", song.c_str());
    return;
  }
  const bool dance = std::filesystem::exists(clips_dir);
  if (!dance) std::printf("long: %s not found; the dance runs are skipped\n", clips_dir.c_str());
  const auto tmp = std::filesystem::temp_directory_path();
  std::printf("== long inputs (CPU backend), %s looped, 44.1 kHz stereo WAV\n", song.c_str());
  double short_beats = 0, short_dance = 0;
  for (double minutes : {10.0, long_minutes}) {
    const std::string wav = (tmp / ("dancegraph-bench-long-" + std::to_string(int(minutes)) + ".wav")).string();
    const std::string out = wav + ".out";
    write_looped_wav(song, minutes, wav);
    const auto [wall, peak_mb] = run_child({"beats", wav, "--backend", "cpu", "--quiet", "-o", out + ".txt"});
    if (minutes == 10.0) short_beats = peak_mb;
    std::printf("beats %6.0f min: wall %7.1f s = %.3f s per minute of audio; peak RSS %7.0f MB (x %.2f the 10-minute run's)\n",
                minutes, wall, wall / minutes, peak_mb, peak_mb / short_beats);
    if (dance) {
      const auto [dwall, dpeak] = run_child({"dance", "--music", wav, "--motion", clips_dir, "--backend", "cpu", "--quiet",
                                             "--width", "640", "--height", "360", "-o", out + ".mp4", "--bvh", out + ".bvh",
                                             "--report", out + ".json"});
      if (minutes == 10.0) short_dance = dpeak;
      std::printf("dance %6.0f min to 360p (MP4, BVH, report): wall %7.1f s = %.2f s per minute; peak RSS %7.0f MB (x %.2f the 10-minute run's)\n",
                  minutes, dwall, dwall / minutes, dpeak, dpeak / short_dance);
    }
    for (const char* ext : {".txt", ".mp4", ".bvh", ".json"}) std::remove((out + ext).c_str());
    std::remove(wav.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string what = "all";
  int64_t n = 16384, vulkan_n = 4096, graph_frames = 50000;
  std::string clips = "../shared/data/bvh/cmu_05_dance_cc";
  std::string song = "../shared/data/audio_beats/gtzan/pop.00001.wav";
  int tile = 0, reps = 3;
  std::string backend = "cpu";
  double long_minutes = 180;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--n" && i + 1 < argc) n = std::atoll(argv[++i]);
    else if (a == "--vulkan-n" && i + 1 < argc) vulkan_n = std::atoll(argv[++i]);
    else if (a == "--frames" && i + 1 < argc) graph_frames = std::atoll(argv[++i]);
    else if (a == "--clips" && i + 1 < argc) clips = argv[++i];
    else if (a == "--song" && i + 1 < argc) song = argv[++i];
    else if (a == "--tile" && i + 1 < argc) tile = std::atoi(argv[++i]);
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--long-minutes" && i + 1 < argc) long_minutes = std::atof(argv[++i]);
    else if (a == "--backend" && i + 1 < argc && (std::string(argv[i + 1]) == "cpu" || std::string(argv[i + 1]) == "vulkan")) backend = argv[++i];
    else if (a == "similarity" || a == "spectrogram" || a == "render" || a == "graph" || a == "e2e" || a == "long" || a == "mpi" || a == "mpi-rank" || a == "all") what = a;
    else {
      std::fprintf(stderr, "usage: dancegraph-bench [similarity|spectrogram|render|graph|e2e|long|mpi|all] [--n N] [--vulkan-n N] [--frames N] [--clips DIR] [--song FILE] [--tile N] [--reps N] [--long-minutes M] [--backend cpu|vulkan (graph)]\n");
      return 2;
    }
  }
  if (what == "all" || what == "similarity") bench_similarity(n, vulkan_n, 96);
  if (what == "all" || what == "spectrogram") bench_spectrogram(60);
  if (what == "all" || what == "render") bench_render();
  if (what == "all" || what == "graph") bench_graph(clips, graph_frames, tile, std::max(1, reps), backend);
  if (what == "all" || what == "e2e") bench_e2e(song, clips);
  if (what == "all" || what == "long") bench_long(song, clips, long_minutes);
  if (what == "all" || what == "mpi") bench_mpi(clips, graph_frames);
  if (what == "mpi-rank") bench_mpi_rank(clips, graph_frames);
  return 0;
}
