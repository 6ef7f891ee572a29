// Outputs under crashes and concurrency: a killed writer leaves a partial file named for its
// process, which the next writer into the folder removes once that process is gone (never a live
// one's); two writers of one target leave one complete file.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "host/util/atomic_file.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

namespace fs = std::filesystem;

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A child that opens `target` through AtomicFile, writes, then dies by SIGKILL before committing.
pid_t killed_writer(const std::string& target) {
  const pid_t pid = fork();
  if (pid == 0) {
    AtomicFile f(target);
    std::fputs("half of a file", f.stream());
    std::fflush(f.stream());
    ::raise(SIGKILL);
    _exit(0);  // not reached
  }
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  return pid;
}

TEST(AtomicFile, AKilledWritersPartialIsNamedForItAndTheNextWriterRemovesIt) {
  const std::string dir = test::temp_dir("killed-writer");
  const pid_t dead = killed_writer(dir + "/dance.bvh");
  const std::string partial = dir + "/.partial-" + std::to_string(dead) + "-dance.bvh";
  ASSERT_TRUE(fs::exists(partial)) << "the killed writer's partial file is named for it";
  EXPECT_FALSE(fs::exists(dir + "/dance.bvh"));

  // A live writer in another process, holding its partial open until told to finish.
  int go[2];
  ASSERT_EQ(pipe(go), 0);
  const pid_t live = fork();
  if (live == 0) {
    close(go[1]);
    AtomicFile f(dir + "/report.json");
    std::fputs("{\"complete\": true}", f.stream());
    char c;
    if (read(go[0], &c, 1) != 1) _exit(2);
    f.commit();
    _exit(0);
  }
  close(go[0]);
  const std::string live_partial = dir + "/.partial-" + std::to_string(live) + "-report.json";
  for (int i = 0; i < 500 && !fs::exists(live_partial); ++i) usleep(10000);
  ASSERT_TRUE(fs::exists(live_partial));

  // The next writer into the folder: the dead writer's partial goes, the live one's stays.
  write_file_atomic(dir + "/other.txt", "next run");
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_TRUE(fs::exists(live_partial));
  EXPECT_EQ(read_all(dir + "/other.txt"), "next run");

  ASSERT_EQ(write(go[1], "x", 1), 1);
  int status = 0;
  waitpid(live, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(read_all(dir + "/report.json"), "{\"complete\": true}");
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
}

// Two processes writing the same target at once, many times over: the target is always one
// writer's complete contents, never a mix, and no partial file is left.
TEST(AtomicFile, TwoWritersOfOneTargetLeaveOneCompleteFile) {
  const std::string dir = test::temp_dir("two-writers");
  const std::string target = dir + "/same.txt";
  const std::string a(200000, 'a'), b(300000, 'b');
  for (int round = 0; round < 20; ++round) {
    pid_t kids[2];
    for (int k = 0; k < 2; ++k) {
      kids[k] = fork();
      if (kids[k] == 0) {
        const std::string& body = k ? b : a;
        AtomicFile f(target);
        for (size_t at = 0; at < body.size(); at += 1000) std::fwrite(body.data() + at, 1, 1000, f.stream());
        f.commit();
        _exit(0);
      }
    }
    for (pid_t kid : kids) {
      int status = 0;
      waitpid(kid, &status, 0);
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    }
    const std::string got = read_all(target);
    EXPECT_TRUE(got == a || got == b) << "round " << round << ": " << got.size() << " bytes, a mix";
  }
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace dg
