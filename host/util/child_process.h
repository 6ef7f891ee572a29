// A program run in a child process, measured: its exit status, wall time and its own peak
// resident memory, for the benchmarks and tests that judge what a run of dancegraph holds.
#pragma once
#include <string>
#include <vector>

namespace dg {

struct ChildRun {
  int exit_status = -1;  // the exit code; -1 if a signal ended it or it could not be started
  double wall_s = 0;
  double peak_rss_mb = 0;  // the high-water mark of the program's own memory (VmHWM)
};

// Runs argv[0] with arguments argv[1...], its standard output to `stdout_path` (kept as the
// caller's when empty), and waits for it. The peak is read from /proc/<pid>/status from its exec
// on, every millisecond: wait4's ru_maxrss would also count the copy of the caller's memory that
// the child holds between fork and exec, so a test process grown by earlier tests inflated it.
ChildRun run_measured(const std::vector<std::string>& argv, const std::string& stdout_path = "");

// The high-water mark of a process's resident memory (VmHWM of /proc/<pid>/status), in kB: this
// process's where pid is 0; 0 where there is none (a process that has exited).
long high_water_kb(int pid = 0);

}  // namespace dg
