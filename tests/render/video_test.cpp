// Video output that cannot be written or is interrupted leaves nothing behind.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <malloc.h>
#include <thread>

#include "assets/demo_motion.h"
#include "host/io/audio.h"
#include "host/util/error.h"
#include "host/motion/motion.h"
#include "host/synth/synthesis.h"
#include "render/plot.h"
#include "render/rasterizer.h"
#include "render/video.h"
#include "tests/support/test_support.h"

#include <nlohmann/json.hpp>

namespace dg {
namespace {

TEST(Video, UnwritablePathIsAnOutputErrorAndLeavesNothing) {
  VideoOptions vo;
  vo.width = 64, vo.height = 64;
  EXPECT_THROW(VideoWriter("/nonexistent-folder/x.mp4", vo, nullptr), Error);
  const std::string dir = test::temp_dir("video-abort");
  {
    VideoWriter w(dir + "/x.mp4", vo, nullptr);
    std::vector<unsigned char> px(64 * 64 * 3, 128);
    w.add_frame(px.data());
    // destroyed without finish(): an error or interruption
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

// The audio track is read from the song's file as the frames are encoded (never held whole): all
// of it arrives, in order, at the source's rate and channels.
TEST(Video, AudioTrackStreamsFromTheSongFile) {
  const std::string dir = test::temp_dir("video-audio");
  std::vector<float> song;
  for (int i = 0; i < 48000 * 4; ++i) {
    const float v = (i < 48000 * 2 ? 0.1f : 0.4f) * std::sin(2 * 3.14159265f * 440.0f * i / 48000.0f);
    song.push_back(v), song.push_back(-v);
  }
  write_wav(dir + "/song.wav", song, 48000, 2);
  VideoOptions vo;
  vo.width = 64, vo.height = 64, vo.fps = 30;
  {
    AudioFileReader track(dir + "/song.wav", 0, 0);
    VideoWriter w(dir + "/x.mp4", vo, &track);
    std::vector<unsigned char> px(64 * 64 * 3, 128);
    for (int i = 0; i < 120; ++i) w.add_frame(px.data());
    w.finish();
  }
  const Audio back = decode_audio(dir + "/x.mp4", 0, 0);
  EXPECT_EQ(back.sample_rate, 48000);
  EXPECT_EQ(back.channels, 2);
  EXPECT_NEAR(back.duration(), 4.0, 0.05);
  auto rms = [&](double t0, double t1) {
    double e = 0;
    const size_t a = size_t(t0 * 48000) * 2, b = size_t(t1 * 48000) * 2;
    for (size_t i = a; i < b; ++i) e += double(back.samples[i]) * back.samples[i];
    return std::sqrt(e / double(b - a));
  };
  EXPECT_NEAR(rms(0.2, 1.8), 0.1 / std::sqrt(2.0), 0.01);
  EXPECT_NEAR(rms(2.2, 3.8), 0.4 / std::sqrt(2.0), 0.03);
}

// Starts `dancegraph demo -o DIR/demo.mp4` in the background and waits until its video's partial
// file exists (inside rendering), however fast the machine: a fixed delay could outlast the whole
// run. Returns the run's pid and sets `partial` to that file (VideoWriter's name for it); pid 0
// when the demo never started writing.
int start_demo_until_writing(const std::string& dir, std::string& partial) {
  const std::string cmd = std::string(DG_BINARY) + " demo -o " + dir + "/demo.mp4 --quiet > /dev/null 2>&1 & echo $!";
  FILE* f = popen(cmd.c_str(), "r");
  int pid = 0;
  if (fscanf(f, "%d", &pid) != 1) pid = 0;
  pclose(f);
  if (pid <= 0) return 0;
  partial = dir + "/.partial-" + std::to_string(pid) + "-demo.mp4";
  for (int i = 0; i < 6000 && !std::filesystem::exists(partial) && kill(pid, 0) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return std::filesystem::exists(partial) ? pid : 0;
}

TEST(Video, InterruptedRunLeavesNoPartialFile) {
  const std::string dir = test::temp_dir("interrupt");
  std::string video_temp;
  const int pid = start_demo_until_writing(dir, video_temp);
  ASSERT_GT(pid, 0) << "the demo never started writing its video";
  kill(pid, SIGINT);
  for (int i = 0; i < 100 && kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(std::filesystem::exists(dir + "/demo.mp4"));
  for (auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().string().find(".partial"), std::string::npos) << e.path();
}

// Killed outright (SIGKILL: nothing can clean up), a run leaves only its partial file, named as
// partial and for its process; the next run writing into that folder removes it.
TEST(Video, AKilledRunLeavesOnlyItsNamedPartialWhichTheNextRunRemoves) {
  const std::string dir = test::temp_dir("sigkill");
  std::string video_temp;
  const int pid = start_demo_until_writing(dir, video_temp);
  ASSERT_GT(pid, 0) << "the demo never started writing its video";
  kill(pid, SIGKILL);
  for (int i = 0; i < 100 && kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(std::filesystem::exists(dir + "/demo.mp4"));
  EXPECT_TRUE(std::filesystem::exists(video_temp)) << "a SIGKILLed writer cannot remove its partial";
  // The next run into the folder.
  std::vector<double> clicks;
  for (double t = 0.5; t < 5.5; t += 0.5) clicks.push_back(t);
  std::vector<float> song(22050 * 6, 0.0f);
  for (double t : clicks)
    for (int k = 0; k < 200; ++k) song[static_cast<size_t>(t * 22050) + k] = 0.8f * std::sin(k * 0.3f) * std::exp(-k / 60.0f);
  write_wav(dir + "/clicks.wav", song, 22050, 1);
  const std::string next = std::string(DG_BINARY) + " beats " + dir + "/clicks.wav -o " + dir + "/beats.txt --quiet";
  ASSERT_EQ(std::system(next.c_str()), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/beats.txt"));
  EXPECT_FALSE(std::filesystem::exists(video_temp)) << "the next run removes a dead writer's partial";
}

double stream_start(const std::string& mp4, const char* stream) {
  FILE* f = popen(("ffprobe -v error -select_streams " + std::string(stream) + " -show_entries stream=start_time -of csv=p=0 " + mp4).c_str(), "r");
  double t = NAN;
  if (std::fscanf(f, "%lf", &t) != 1) t = NAN;
  pclose(f);
  return t;
}

// Whether mallinfo2 sees this program's heap (a sanitizer's allocator is not glibc's).
bool heap_is_measurable() {
  const size_t before = mallinfo2().uordblks;
  std::unique_ptr<char[]> block(new char[1 << 20]);
  block[0] = 1;
  const size_t after = mallinfo2().uordblks;
  return after >= before + (1 << 20);
}

// A long video in fragments: the muxer's heap stays flat where faststart's grows with every packet
// (its index, kept until the trailer), and the file shows the same frames and the same audio. The
// streams start as the faststart file's do: the video at 0, the audio's AAC priming frame before 0
// by its edit list (libavformat's demuxer does not trim it in fragments, as it does with faststart;
// Chromium does, in both).
TEST(Video, AFragmentedVideoHoldsNoIndexAndShowsTheSameFramesAndAudio) {
  if (std::system("command -v ffmpeg > /dev/null && command -v ffprobe > /dev/null") != 0) {
    if (test::in_ci()) FAIL() << "ffmpeg or ffprobe missing";
    GTEST_SKIP() << "ffmpeg not installed";
  }
  const std::string dir = test::temp_dir("video-fragments");
  const int rate = 22050, frames = 2400;  // 80 s at 30 fps
  std::vector<float> song;
  // Silent for its first half second, then a tone that rises a step a second.
  for (int i = 0; i < rate * 80; ++i)
    song.push_back(i < rate / 2 ? 0.0f : 0.3f * std::sin(2 * 3.14159265f * (220.0f + (i / rate) * 20.0f) * i / rate));
  write_wav(dir + "/song.wav", song, rate, 1);
  VideoOptions vo;
  vo.width = 64, vo.height = 64, vo.fps = 30, vo.preset = "ultrafast";
  size_t growth[2] = {0, 0};
  for (int fragmented = 0; fragmented < 2; ++fragmented) {
    vo.fragmented = fragmented;
    AudioFileReader track(dir + "/song.wav", 0, 0);
    VideoWriter w(dir + (fragmented ? "/fragments.mp4" : "/faststart.mp4"), vo, &track);
    std::vector<unsigned char> px(64 * 64 * 3);
    // From frame 300 (the encoders' buffers all taken) to a whole number of GOPs later, so that
    // the fragment the muxer is filling is as full at both ends.
    const int first = 300, last = first + (frames - first - 60) / 60 * 60;
    size_t at_first = 0, at_last = 0;
    for (int i = 0; i < frames; ++i) {
      for (size_t k = 0; k < px.size(); ++k) px[k] = static_cast<unsigned char>((k / 3 % 64) * 2 + i * 3 + (k % 3) * 40);
      w.add_frame(px.data());
      if (i == first) at_first = mallinfo2().uordblks;
      if (i == last) at_last = mallinfo2().uordblks;
    }
    growth[fragmented] = at_last > at_first ? at_last - at_first : 0;
    w.finish();
  }
  // Faststart's index grows by 64 KB (1024 entries) every 600 frames or so here, about 110 B a
  // frame. In fragments the muxer holds one GOP's (60 frames) entries and data. Both grow by some
  // 15 B a frame besides (measured: 31 KB over these 2,040 frames in fragments).
  if (heap_is_measurable()) {
    EXPECT_GT(growth[0], size_t(80) * 2040) << "faststart's index was expected to grow";
    EXPECT_LT(growth[1], growth[0] / 4) << "the fragmented muxer's heap grew " << growth[1] << " B, faststart's " << growth[0];
  } else {
    std::printf("the heap's growth is not checked: mallinfo2 does not see this allocator (a sanitizer's)\n");
  }

  std::ifstream in(dir + "/fragments.mp4", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t moofs = 0;
  for (size_t at = bytes.find("moof"); at != std::string::npos; at = bytes.find("moof", at + 4)) ++moofs;
  EXPECT_GE(moofs, size_t(frames / 60));  // a fragment per 2-s GOP

  const auto fast = test::decoded_frame_hashes(dir + "/faststart.mp4"), frag = test::decoded_frame_hashes(dir + "/fragments.mp4");
  EXPECT_EQ(fast.size(), size_t(frames));
  EXPECT_EQ(frag, fast);
  EXPECT_EQ(stream_start(dir + "/faststart.mp4", "v"), 0.0);
  EXPECT_EQ(stream_start(dir + "/fragments.mp4", "v"), 0.0);
  EXPECT_EQ(stream_start(dir + "/faststart.mp4", "a"), 0.0);
  EXPECT_NEAR(stream_start(dir + "/fragments.mp4", "a"), -1024.0 / rate, 1e-5);
  const Audio a = decode_audio(dir + "/faststart.mp4", 0, 0), b = decode_audio(dir + "/fragments.mp4", 0, 0);
  ASSERT_EQ(b.samples.size(), a.samples.size() + 1024);
  EXPECT_TRUE(std::equal(a.samples.begin(), a.samples.end(), b.samples.begin() + 1024)) << "the audio after the priming differs";

  // In a browser: the same audio from both (the priming trimmed, the tone starting at 0.5 s), and
  // the same frame after a seek into the first, a middle and the last fragment.
  REQUIRE_WEB_CLIENTS();
  const double at[] = {(15 + 0.5) / 30, (1200 + 0.5) / 30, (2390 + 0.5) / 30};
  const nlohmann::json r = test::run_node("play_video.mjs " + std::to_string(at[0]) + "," + std::to_string(at[1]) + "," +
                                          std::to_string(at[2]) + " " + dir + "/faststart.mp4 " + dir + "/fragments.mp4");
  ASSERT_FALSE(r.contains("error")) << r.dump();
  for (const char* f : {"file0", "file1"}) {
    EXPECT_EQ(r[f]["audio"]["samples"], r["file0"]["audio"]["samples"]) << r.dump();
    EXPECT_NEAR(r[f]["audio"]["first_sound_s"].get<double>(), 0.5, 0.002) << f << " " << r.dump();
    EXPECT_NEAR(r[f]["duration"].get<double>(), 80.0, 0.05) << r.dump();
    EXPECT_EQ(r[f]["pixel_sums"], r["file0"]["pixel_sums"]) << r.dump();
  }
  EXPECT_NE(r["file0"]["pixel_sums"][0], r["file0"]["pixel_sums"][1]) << "the frames at the seek points should differ";
}

}  // namespace
}  // namespace dg
