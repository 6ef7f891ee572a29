// Video output that cannot be written or is interrupted leaves nothing behind.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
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


}  // namespace
}  // namespace dg
