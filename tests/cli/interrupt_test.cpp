// Ctrl-C works everywhere: graph, beats, motion and conformance, interrupted in the middle of
// their work, stop within a second with exit code 130 and leave no output (nor a temporary).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "assets/demo_motion.h"
#include "host/io/audio.h"
#include "host/io/bvh.h"
#include "tests/support/test_support.h"

extern char** environ;

namespace dg {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Interrupted {
  int exit_code = -1;
  double seconds_to_exit = 1e9;  // from SIGINT to the process's end
  bool ran_long_enough = false;  // still running when interrupted
};

// Whether process `pid` catches SIGINT (its handler is installed): bit 1 of SigCgt in its status.
bool catches_sigint(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("SigCgt:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> (SIGINT - 1)) & 1;
  return false;
}

// Runs dancegraph with `args`, sends SIGINT `delay` seconds after it has installed its handler (a
// sanitizer build on a busy machine can take longer than the delay to start, and the signal's
// default action then killed it) and times the exit.
Interrupted interrupt_after(const std::vector<std::string>& args, double delay) {
  std::vector<std::string> argv_s = {DG_BINARY};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  Interrupted r;
  if (posix_spawn(&pid, DG_BINARY, &fa, nullptr, argv.data(), environ) != 0) return r;
  posix_spawn_file_actions_destroy(&fa);
  int status = 0;
  for (const auto start = Clock::now(); !catches_sigint(pid) && Clock::now() - start < std::chrono::seconds(30);) {
    if (waitpid(pid, &status, WNOHANG) != 0) {
      r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      return r;  // it ended before it could be interrupted
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(delay));
  r.ran_long_enough = waitpid(pid, &status, WNOHANG) == 0;
  if (!r.ran_long_enough) {
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  }
  const auto t0 = Clock::now();
  kill(pid, SIGINT);
  waitpid(pid, &status, 0);
  r.seconds_to_exit = std::chrono::duration<double>(Clock::now() - t0).count();
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class Interrupt : public ::testing::Test {
 protected:
  // Inputs that take seconds: a 40-minute song at 8 kHz, a 40,000-frame clip, twenty clips.
  static void SetUpTestSuite() {
    dir_ = new std::string(test::temp_dir("interrupt_inputs"));
    const int sr = 8000;
    std::vector<float> song(static_cast<size_t>(sr) * 60 * 40, 0.0f);
    for (size_t i = 0; i < song.size(); i += sr / 2)
      for (int k = 0; k < 200; ++k) song[i + k] = 0.6f * std::exp(-k / 40.0f) * ((k * 7919) % 13 - 6) / 6.0f;
    write_wav(*dir_ + "/long.wav", song, sr, 1);
    BvhClip clip = assets::make_demo_motion_library()[0].bvh;
    const int64_t f0 = clip.frames;
    for (int64_t f = f0; f < 40000; ++f)
      clip.motion.insert(clip.motion.end(), clip.motion.begin() + (f % f0) * clip.channels,
                         clip.motion.begin() + (f % f0 + 1) * clip.channels);
    clip.frames = 40000;
    fs::create_directories(*dir_ + "/long");
    write_bvh(*dir_ + "/long/long.bvh", clip);
    BvhClip mid = clip;
    mid.frames = 8000;
    mid.motion.resize(mid.frames * mid.channels);
    fs::create_directories(*dir_ + "/many");
    for (int i = 0; i < 20; ++i) write_bvh(*dir_ + "/many/clip" + std::to_string(i) + ".bvh", mid);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string d() { return *dir_; }
  static void expect_stopped(const Interrupted& r, const std::string& what) {
    ASSERT_TRUE(r.ran_long_enough) << what << " finished before the interrupt (exit " << r.exit_code
                                   << "): its input is too small for this machine";
    EXPECT_EQ(r.exit_code, 130) << what;
    EXPECT_LT(r.seconds_to_exit, 1.0) << what;
    std::cout << what << ": stopped " << r.seconds_to_exit << " s after SIGINT\n";
  }
  static void expect_no_output(const std::string& out_dir) {
    for (auto& e : fs::directory_iterator(out_dir)) ADD_FAILURE() << "left behind: " << e.path();
  }
  static std::string* dir_;
};
std::string* Interrupt::dir_ = nullptr;

TEST_F(Interrupt, GraphStopsWithinASecond) {
  const std::string out = test::temp_dir("interrupt_graph");
  // At 120 fps the clip keeps 80,000 frames: a similarity pass of several seconds, which the
  // interrupt finds running (at 30 fps it took 0.4 s and the build could end first).
  expect_stopped(interrupt_after({"graph", d() + "/long", "-o", out + "/g.dgraph", "--backend", "cpu", "--fps", "120"}, 1.0), "graph");
  expect_no_output(out);
}

TEST_F(Interrupt, BeatsStopsWithinASecond) {
  const std::string out = test::temp_dir("interrupt_beats");
  expect_stopped(interrupt_after({"beats", d() + "/long.wav", "--sample-rate", "8000", "--nfft", "1024", "--hop", "256",
                                  "--backend", "cpu", "--format", "json", "-o", out + "/b.json"},
                                 0.6),
                 "beats");
  expect_no_output(out);
}

TEST_F(Interrupt, MotionStopsWithinASecond) {
  const std::string out = test::temp_dir("interrupt_motion");
  expect_stopped(interrupt_after({"motion", d() + "/many", "--json", "-o", out + "/m.json"}, 0.5), "motion");
  expect_no_output(out);
}

TEST_F(Interrupt, ConformanceStopsWithinASecond) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  expect_stopped(interrupt_after({"conformance", "--data", d()}, 1.0), "conformance");
}

}  // namespace
}  // namespace dg
