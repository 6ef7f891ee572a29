#include "host/util/child_process.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "host/util/stopwatch.h"

namespace dg {
long high_water_kb(int pid) {
  char path[64];
  if (pid == 0) std::snprintf(path, sizeof path, "/proc/self/status");
  else std::snprintf(path, sizeof path, "/proc/%d/status", pid);
  FILE* f = std::fopen(path, "r");
  if (!f) return 0;
  char line[256];
  long kb = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::strncmp(line, "VmHWM:", 6) == 0) kb = std::atol(line + 6);
  std::fclose(f);
  return kb;
}

ChildRun run_measured(const std::vector<std::string>& argv, const std::string& stdout_path) {
  ChildRun run;
  if (argv.empty()) return run;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const Stopwatch watch;
  // Closed on exec: its end of file tells that the child is the program now, no longer the
  // caller's copy, whose high-water mark is the caller's.
  int exec_pipe[2];
  if (pipe2(exec_pipe, O_CLOEXEC) != 0) return run;
  std::fflush(stdout);  // else the child writes the caller's buffered lines a second time
  const pid_t pid = fork();
  if (pid < 0) {
    close(exec_pipe[0]), close(exec_pipe[1]);
    return run;
  }
  if (pid == 0) {
    close(exec_pipe[0]);
    if (!stdout_path.empty()) {
      const int fd = open(stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0 || dup2(fd, STDOUT_FILENO) < 0) _exit(126);
      close(fd);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  close(exec_pipe[1]);
  char byte;
  while (read(exec_pipe[0], &byte, 1) < 0 && errno == EINTR) {
  }
  close(exec_pipe[0]);
  // The high-water mark only rises, so the last reading before the child exits is its peak, but
  // for what it adds in its last millisecond.
  long peak_kb = 0;
  int status = 0;
  while (true) {
    const long kb = high_water_kb(static_cast<int>(pid));
    if (kb > peak_kb) peak_kb = kb;
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) return run;  // not ours to wait for: no status to report
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  run.wall_s = watch.seconds();
  run.peak_rss_mb = peak_kb / 1024.0;
  run.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

}  // namespace dg
