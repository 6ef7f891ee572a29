// The music analysis in blocks: the result does not depend on the block size (the spectrogram and
// onset kernels at block boundaries, on both backends), a file analysed in two streaming passes
// equals the same song analysed in memory, and a 20-minute song's peak memory stays flat.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "host/music/frame_curves.h"
#include "host/util/child_process.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

FrameCurves curves_of(const std::vector<float>& x, int block, compute::Backend& backend, MusicParams p = {}) {
  p.block_frames = block;
  double peak = 0;
  for (float v : x) peak = std::max(peak, double(std::abs(v)));
  SpectralBlocks blocks(p, backend, static_cast<int64_t>(x.size()), peak);
  // Fed in uneven pieces, as a decoder hands them.
  for (size_t at = 0, piece = 1000; at < x.size(); at += piece, piece = piece * 7 % 9973 + 100)
    blocks.push(x.data() + at, std::min(piece, x.size() - at));
  return blocks.finish();
}

// The largest difference between two curves, relative to the larger's largest magnitude.
template <class V>
double relative_gap(const V& a, const V& b) {
  double gap = 0, top = 1e-30;
  for (size_t i = 0; i < a.size(); ++i) gap = std::max(gap, double(std::abs(a[i] - b[i]))), top = std::max(top, double(std::abs(a[i])));
  return gap / top;
}

// Two analyses that must agree bit for bit: the beats, the bars and every per-beat and per-frame
// feature built on them.
void expect_same_features(const MusicFeatures& a, const MusicFeatures& b, const std::string& what) {
  EXPECT_EQ(a.beats, b.beats) << what;
  EXPECT_EQ(a.beat_in_bar, b.beat_in_bar) << what;
  EXPECT_EQ(a.downbeats, b.downbeats) << what;
  EXPECT_EQ(a.meter, b.meter) << what;
  EXPECT_EQ(a.subdivision, b.subdivision) << what;
  EXPECT_EQ(a.downbeat_confidence, b.downbeat_confidence) << what;
  EXPECT_EQ(a.chord_change, b.chord_change) << what;
  EXPECT_EQ(a.asc_beat, b.asc_beat) << what;
  EXPECT_EQ(a.intensity, b.intensity) << what;
  EXPECT_EQ(a.onset, b.onset) << what;
}

TEST(Streaming, BlockSizeChangesNothingOnTheCpu) {
  const auto song = test::metre_song(117, {{4, 2, 6}}, 22050);
  auto cpu = compute::make_cpu_backend();
  const FrameCurves whole = curves_of(song.samples, 1 << 20, *cpu);
  ASSERT_GT(whole.frames, 2000);
  for (int block : {16, 37, 1000, 4096}) {
    const FrameCurves b = curves_of(song.samples, block, *cpu);
    EXPECT_EQ(b.onset, whole.onset) << block;
    EXPECT_EQ(b.band, whole.band) << block;
    EXPECT_EQ(b.low_band, whole.low_band) << block;
    EXPECT_EQ(b.high_band, whole.high_band) << block;
    EXPECT_EQ(b.melody_db, whole.melody_db) << block;
    EXPECT_EQ(b.chord_peak_start, whole.chord_peak_start) << block;
    EXPECT_EQ(b.chord_peak_bin, whole.chord_peak_bin) << block;
    EXPECT_EQ(b.chord_peak_power, whole.chord_peak_power) << block;
    for (int64_t t = 0; t < whole.frames; ++t) ASSERT_EQ(b.chroma[t], whole.chroma[t]) << block << " frame " << t;
  }
  // And the features built on them.
  MusicParams small;
  small.block_frames = 37;
  const MusicFeatures a = analyze_music(song.samples, MusicParams{}, *cpu, "a"), s = analyze_music(song.samples, small, *cpu, "s");
  expect_same_features(a, s, "block 37");
}

// Vulkan in small blocks against the CPU in one block: each curve within 1e-4 of its range (the
// FFTs round differently: VkFFT in float, the CPU path in FFTW's float plans), and the beats alike.
TEST(Streaming, VulkanBlocksAgreeWithTheCpu) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  const auto song = test::metre_song(117, {{4, 2, 6}}, 22050);
  auto cpu = compute::make_cpu_backend();
  const FrameCurves c = curves_of(song.samples, 1 << 20, *cpu), v = curves_of(song.samples, 700, *vkb);
  EXPECT_LT(relative_gap(c.onset, v.onset), 1e-4);
  EXPECT_LT(relative_gap(c.band, v.band), 1e-4);
  EXPECT_LT(relative_gap(c.low_band, v.low_band), 1e-4);
  EXPECT_LT(relative_gap(c.high_band, v.high_band), 1e-4);
  EXPECT_LT(relative_gap(c.melody_db, v.melody_db), 1e-4);
  MusicParams small;
  small.block_frames = 700;
  const MusicFeatures a = analyze_music(song.samples, MusicParams{}, *cpu, "a"), b = analyze_music(song.samples, small, *vkb, "b");
  ASSERT_EQ(a.beats.size(), b.beats.size());
  for (size_t i = 0; i < a.beats.size(); ++i) EXPECT_NEAR(a.beats[i], b.beats[i], 1e-3);
  EXPECT_EQ(a.downbeats.size(), b.downbeats.size());
  // A second pass on the device (a long song's chroma and chord peaks) gives what holding them does.
  small.hold_chroma_s = 0;
  const MusicFeatures second = analyze_music(song.samples, small, *vkb, "second");
  EXPECT_EQ(second.beats, b.beats);
  EXPECT_EQ(second.downbeats, b.downbeats);
  EXPECT_EQ(second.chord_change, b.chord_change);
}

// A second decode that yields fewer or more samples than the first pass counted (a damaged
// stream): the missing ones count as silence, the extra ones are ignored, nothing is read out of
// bounds.
TEST(Streaming, ASecondPassOfAnotherLengthIsPaddedOrCut) {
  const auto song = test::metre_song(117, {{4, 2, 2}}, 22050);
  auto cpu = compute::make_cpu_backend();
  const int64_t total = static_cast<int64_t>(song.samples.size());
  SpectralBlocks shorter(MusicParams{}, *cpu, total, 1.0);
  shorter.push(song.samples.data(), song.samples.size() / 2);
  const FrameCurves a = shorter.finish();
  EXPECT_EQ(a.frames, compute::spectrogram_frames(total, 2048, 128));
  EXPECT_EQ(a.onset.back(), 0.0f);
  std::vector<float> longer = song.samples;
  longer.insert(longer.end(), 100000, 0.5f);
  SpectralBlocks extra(MusicParams{}, *cpu, total, 1.0);
  extra.push(longer.data(), longer.size());
  const FrameCurves b = extra.finish();
  SpectralBlocks exact(MusicParams{}, *cpu, total, 1.0);
  exact.push(song.samples.data(), song.samples.size());
  EXPECT_EQ(b.onset, exact.finish().onset);
}

// Strips that touch and repeat (two beats on one frame open the same one-frame strip): each strip
// sums exactly the frames inside it, as a loop over each strip's frames does.
TEST(Streaming, StripSumsAddEachFrameToEveryStripThatHoldsIt) {
  const std::vector<int64_t> begin{0, 2, 2, 3, 7}, end{2, 3, 3, 7, 8};
  StripSums sums(begin, end, 4);
  std::vector<std::array<float, 12>> chroma(9);
  std::vector<TimbreBands> timbre(9);
  for (int64_t t = 0; t < 9; ++t) {
    for (int q = 0; q < 12; ++q) chroma[t][q] = static_cast<float>(t * 12 + q);
    for (int k = 0; k < kTimbreBands; ++k) timbre[t][k] = static_cast<float>(t * 100 + k);
    const uint16_t bins[2] = {1, static_cast<uint16_t>(1 + t % 4)};
    const float power[2] = {1.0f, static_cast<float>(t)};
    sums.add(SyncFrame{t, &chroma[t], &timbre[t], bins, power, 2});
  }
  ASSERT_EQ(sums.size(), begin.size());
  for (size_t b = 0; b < begin.size(); ++b) {
    std::array<double, 12> want{};
    std::array<double, kTimbreBands> want_timbre{};
    std::vector<double> hist(6, 0.0);
    for (int64_t t = begin[b]; t < end[b]; ++t) {
      for (int q = 0; q < 12; ++q) want[q] += chroma[t][q];
      for (int k = 0; k < kTimbreBands; ++k) want_timbre[k] += timbre[t][k];
      hist[1] += 1.0, hist[1 + t % 4] += double(t);
    }
    EXPECT_EQ(sums.chroma[b], want) << b;
    EXPECT_EQ(sums.timbre[b], want_timbre) << b;
    EXPECT_EQ(sums.frames(b), end[b] - begin[b]) << b;
    EXPECT_EQ(sums.chord_hist[b], hist) << b;
  }
}

// A long song's second pass for the beat-synchronous features (hold-chroma-s below its length)
// gives what holding every frame's chroma and chord peaks gives, bit for bit: from memory and from
// a file, on a synthetic song in three and on real songs.
TEST(Streaming, TheSecondPassGivesTheBarsAndChordChangesOfTheHeldChroma) {
  DG_REQUIRE_DATA(data);
  auto cpu = compute::make_cpu_backend();
  MusicParams second;
  second.hold_chroma_s = 0;
  const auto song = test::metre_song(104, {{3, 2, 8}}, 22050);
  expect_same_features(analyze_music(song.samples, MusicParams{}, *cpu, "held"), analyze_music(song.samples, second, *cpu, "second"), "waltz");
  int songs = 0;
  for (const char* name : {"gtzan/blues.00002.wav", "gtzan/jazz.00001.wav", "gtzan/reggae.00001.wav", "ballroom/Media-105901.wav"}) {
    const std::string path = data + "/audio_beats/" + name;
    const MusicFeatures held = analyze_music_file(path, MusicParams{}, *cpu);
    ASSERT_GE(held.beats.size(), 10u) << name;
    expect_same_features(held, analyze_music_file(path, second, *cpu), name);
    ++songs;
  }
  EXPECT_EQ(songs, 4);
}

TEST(Streaming, AFileAnalysedInTwoPassesEqualsTheSongInMemory) {
  const auto song = test::metre_song(104, {{3, 2, 8}}, 22050);
  const std::string wav = test::temp_dir("streaming-file") + "/song.wav";
  write_wav(wav, song.samples, 22050, 1);
  auto cpu = compute::make_cpu_backend();
  const Audio a = decode_audio(wav, 22050, 1);
  const MusicFeatures in_memory = analyze_music(a.samples, MusicParams{}, *cpu, wav);
  const MusicFeatures streamed = analyze_music_file(wav, MusicParams{}, *cpu);
  expect_same_features(in_memory, streamed, "in memory against the file");
  EXPECT_EQ(in_memory.loudness.momentary_lufs, streamed.loudness.momentary_lufs);
  EXPECT_EQ(in_memory.loudness.integrated_lufs, streamed.loudness.integrated_lufs);
}

// A 20-minute song through `dancegraph beats`: the child's peak RSS (wait4's rusage) stays far below
// what holding it would take. Held whole, its spectrogram, log spectrogram and d(t,f) alone are
// 3 x 206,000 frames x 1025 bins x 4 B = 2.5 GB.
TEST(Streaming, ATwentyMinuteSongIsAnalysedInFlatMemory) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "under AddressSanitizer the peak RSS is mostly its shadow memory and quarantine (572 MB here)";
#endif
  const auto bars = test::metre_song(120, {{4, 2, 8}}, 22050);  // 16 s, looped
  const std::string dir = test::temp_dir("twenty-minutes");
  const std::string wav = dir + "/long.wav";
  {
    const uint32_t frames = 20 * 60 * 22050;
    std::ofstream out(wav, std::ios::binary);
    auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    auto u16 = [&](uint16_t v) { out.write(reinterpret_cast<const char*>(&v), 2); };
    out.write("RIFF", 4), u32(36 + frames * 2), out.write("WAVEfmt ", 8), u32(16), u16(1), u16(1), u32(22050), u32(44100);
    u16(2), u16(16), out.write("data", 4), u32(frames * 2);
    std::vector<int16_t> pcm(bars.samples.size());
    for (size_t i = 0; i < pcm.size(); ++i) pcm[i] = static_cast<int16_t>(std::lround(bars.samples[i] * 32767));
    for (uint32_t written = 0; written < frames;) {
      const uint32_t n = std::min<uint32_t>(frames - written, static_cast<uint32_t>(pcm.size()));
      out.write(reinterpret_cast<const char*>(pcm.data()), n * 2);
      written += n;
    }
  }
  // The child's own peak, not the test process's copy it holds until exec (run_measured).
  auto peak_of_beats = [&](const char* hold_chroma_s, const std::string& out) {
    const ChildRun run = run_measured({DG_BINARY, "beats", wav, "--backend", "cpu", "--quiet", "--hold-chroma-s", hold_chroma_s, "-o", out});
    EXPECT_EQ(run.exit_status, 0);
    return run.peak_rss_mb;
  };
  // As it runs by default (a second pass for the beat-synchronous features), and holding every
  // frame's chroma and chord peaks: the same beats, and the second pass peaks lower by most of the
  // chroma alone (48 B a frame, 9.9 MB here; this song's few chord peaks add little).
  const double peak_mb = peak_of_beats("600", dir + "/beats.txt");
  const double held_mb = peak_of_beats("1e6", dir + "/held.txt");
  std::printf("20-minute song: dancegraph beats peaked at %.0f MB (%.0f MB holding the chroma)\n", peak_mb, held_mb);
  EXPECT_LT(peak_mb, 300);
  const double chroma_mb = 48.0 * compute::spectrogram_frames(20 * 60 * 22050, 2048, 128) / (1024 * 1024);
  EXPECT_LT(peak_mb, held_mb - 0.75 * chroma_mb);
  std::ifstream beats(dir + "/beats.txt"), held(dir + "/held.txt");
  const std::string text((std::istreambuf_iterator<char>(beats)), {}), held_text((std::istreambuf_iterator<char>(held)), {});
  EXPECT_EQ(text, held_text);
  std::istringstream lines(text);
  int n = 0;
  for (double t; lines >> t;) ++n;
  EXPECT_NEAR(n, 20 * 60 * 2, 20);  // 120 BPM throughout
}

}  // namespace
}  // namespace dg
