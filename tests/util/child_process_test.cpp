// run_measured: the exit status, and the child's own peak memory, not the caller's copy.
#include "host/util/child_process.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace dg {
namespace {

TEST(ChildProcess, TheExitStatusIsTheProgramsAndAMissingProgramIs127) {
  EXPECT_EQ(run_measured({"/bin/sh", "-c", "exit 0"}).exit_status, 0);
  EXPECT_EQ(run_measured({"/bin/sh", "-c", "exit 3"}).exit_status, 3);
  EXPECT_EQ(run_measured({"/nonexistent/program"}).exit_status, 127);
  EXPECT_EQ(run_measured({"/bin/sh", "-c", "kill -9 $$"}).exit_status, -1);
}

// A caller holding 256 MB (touched, so resident) runs a small program: wait4's ru_maxrss reports
// at least the 256 MB the forked copy held before exec; the peak of the program itself is far less.
TEST(ChildProcess, ThePeakIsTheProgramsOwnNotTheCallersCopy) {
  std::vector<char> held(256u << 20);
  std::memset(held.data(), 1, held.size());
  const ChildRun small = run_measured({"/bin/sh", "-c", "sleep 0.05"});
  EXPECT_EQ(small.exit_status, 0);
  EXPECT_GT(small.peak_rss_mb, 0.0);
  EXPECT_LT(small.peak_rss_mb, 64.0);
  // And a program that holds 64 MB itself (the shell keeps a command substitution's output) is
  // seen holding them.
  const ChildRun big = run_measured({"/bin/sh", "-c", "x=$(head -c 67108864 /dev/zero | tr '\\0' a); sleep 0.05"});
  EXPECT_EQ(big.exit_status, 0);
  EXPECT_GT(big.peak_rss_mb, 64.0);
  EXPECT_LT(big.peak_rss_mb, 256.0);
  EXPECT_EQ(held[held.size() / 2], 1);
}

}  // namespace
}  // namespace dg
