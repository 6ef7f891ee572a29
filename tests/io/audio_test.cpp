// Audio decoding: formats, rates, damaged and hostile files (the fuzz findings kept in regress/).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "assets/demo_song.h"
#include "host/io/audio.h"
#include "host/music/analysis.h"
#include "host/util/error.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

TEST(Audio, DecodesCompressedFormatsAndResamples) {
  if (std::system("command -v ffmpeg > /dev/null") != 0) GTEST_SKIP() << "ffmpeg CLI not installed";
  const std::string dir = test::temp_dir("formats");
  std::vector<double> truth;
  for (double t = 0.3; t < 8; t += 0.5) truth.push_back(t);
  auto x = test::click_track(truth, 8, 44100);
  std::vector<float> stereo;
  for (float v : x) stereo.push_back(v), stereo.push_back(v);
  write_wav(dir + "/a.wav", stereo, 44100, 2);
  for (const char* ext : {"mp3", "ogg", "flac", "opus", "m4a"}) {
    const std::string out = dir + "/a." + ext;
    const std::string cmd = "ffmpeg -loglevel error -y -i " + dir + "/a.wav " + out;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << ext;
    Audio a = decode_audio(out, 22050, 1);
    EXPECT_EQ(a.sample_rate, 22050);
    EXPECT_NEAR(a.duration(), 8.0, 0.1) << ext;
    auto cpu = compute::make_cpu_backend();
    MusicFeatures mf = analyze_music(a.samples, MusicParams{}, *cpu, out);
    EXPECT_GE(test::beat_f_measure(truth, mf.beats), 0.9) << ext;
  }
}

TEST(Audio, BadFilesAreClearErrors) {
  const std::string dir = test::temp_dir("badaudio");
  auto expect_input_error = [](const std::string& path, const std::string& needle) {
    try {
      decode_audio(path, 22050, 1);
      ADD_FAILURE() << path << ": expected an error";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Input);
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_input_error(dir + "/missing.wav", "no such file");
  { std::ofstream(dir + "/text.mp3") << "this is not audio at all\n"; }
  expect_input_error(dir + "/text.mp3", "not a readable audio file");
  { std::ofstream(dir + "/empty.wav"); }
  expect_input_error(dir + "/empty.wav", "");
  expect_input_error(dir, "directory");
}

TEST(Audio, TruncatedWavDecodesWhatItCan) {
  const std::string dir = test::temp_dir("trunc");
  std::vector<float> x(44100 * 4, 0.1f);
  write_wav(dir + "/t.wav", x, 44100, 1);
  std::filesystem::resize_file(dir + "/t.wav", 44 + 44100 * 2 * 2);  // half of the data
  Audio a = decode_audio(dir + "/t.wav", 22050, 1);
  EXPECT_NEAR(a.duration(), 2.0, 0.05);
}

// The pull reader (the muxer's source) gives decode_audio's samples exactly, whatever the block
// size it is read in, at the source's rate and resampled; an unreadable file fails on opening.
TEST(Audio, FileReaderGivesTheDecodedSamplesInAnyBlockSize) {
  const std::string dir = test::temp_dir("reader");
  std::vector<float> stereo;
  for (int i = 0; i < 44100 * 3 + 77; ++i)
    stereo.push_back(0.3f * std::sin(0.01f * i)), stereo.push_back(0.2f * std::sin(0.023f * i));
  write_wav(dir + "/a.wav", stereo, 44100, 2);
  for (auto [rate, channels] : {std::pair{0, 0}, std::pair{48000, 2}, std::pair{22050, 1}}) {
    const Audio whole = decode_audio(dir + "/a.wav", rate, channels);
    for (size_t block : {size_t{1}, size_t{7}, size_t{1024}, size_t{1000000}}) {
      AudioFileReader reader(dir + "/a.wav", rate, channels);
      ASSERT_EQ(reader.sample_rate(), whole.sample_rate);
      ASSERT_EQ(reader.channels(), whole.channels);
      std::vector<float> got, buf(block * reader.channels());
      size_t n = 0;
      do {
        n = reader.read(buf.data(), block);
        got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n * reader.channels()));
      } while (n == block);
      EXPECT_EQ(reader.read(buf.data(), block), 0u);
      ASSERT_EQ(got.size(), whole.samples.size()) << rate << " Hz, blocks of " << block;
      EXPECT_TRUE(got == whole.samples) << rate << " Hz, blocks of " << block;
    }
  }
  { std::ofstream(dir + "/text.mp3") << "this is not audio at all\n"; }
  try {
    AudioFileReader reader(dir + "/text.mp3", 0, 0);
    ADD_FAILURE() << "opened a text file";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
    EXPECT_NE(std::string(e.what()).find("text.mp3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dg

namespace dg {
namespace {
// The files of tests/regress whose names start with prefix (fuzz findings kept as tests).
std::vector<std::string> regress_files(const std::string& prefix) {
  std::vector<std::string> files;
  for (auto& e : std::filesystem::directory_iterator(std::string(DG_SOURCE_DIR) + "/tests/regress"))
    if (e.path().filename().string().rfind(prefix, 0) == 0) files.push_back(e.path().string());
  return files;
}

// Regression: inputs the audio fuzzer found (tests/regress/audio_slow_*.wav): ~110-byte WAVs whose
// header claims 268 MHz (FFmpeg spent 25 s and 2 GB probing them before we refused), and a 479-byte
// WAV at 1 Hz that resampled to 24 minutes of garbage.
TEST(Audio, FuzzFindingsAreRefusedQuickly) {
  const auto files = regress_files("audio_");
  for (const auto& file : files) {
    try {
      decode_audio(file, 22050, 1);
      ADD_FAILURE() << file << " decoded";
    } catch (const Error& err) {
      EXPECT_EQ(err.kind(), ErrorKind::Input);
      EXPECT_NE(std::string(err.what()).find("implausible"), std::string::npos) << err.what();
    }
  }
  EXPECT_GE(files.size(), 1u);
}

// Regression: a fuzzed 2 kB MPEG-1 layer I stream whose decoded frames change format mid-way;
// swr, set up for the first, read a channel plane the frame did not have (SEGV in libswresample).
TEST(Audio, FuzzCrashesDecodeOrFailCleanly) {
  const auto files = regress_files("crash_audio_");
  for (const auto& file : files) {
    try {
      Audio a = decode_audio(file, 22050, 1);
      EXPECT_EQ(a.channels, 1);
      for (float v : a.samples) ASSERT_TRUE(std::isfinite(v));
    } catch (const Error& err) {
      EXPECT_EQ(err.kind(), ErrorKind::Input) << err.what();
    }
  }
  EXPECT_GE(files.size(), 1u);
}
}  // namespace
}  // namespace dg
