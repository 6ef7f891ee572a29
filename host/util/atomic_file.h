// An output written to a temporary file beside the target and renamed over it on commit();
// destroyed without commit() (an error, an interruption) it removes the temporary, so no
// half-written file ever sits at the target path.
#pragma once
#include <cstdio>
#include <string>

namespace dg {

class AtomicFile {
 public:
  explicit AtomicFile(std::string target);  // throws dg::Error(Output) naming the path
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  FILE* stream() { return file_; }
  void commit();        // flush, fsync, rename; throws dg::Error(Output) on a full disk etc.

 private:
  std::string target_, temp_;
  FILE* file_ = nullptr;
  bool committed_ = false;
};

// The one temporary-file name of every output: beside the target, hidden, marked partial, with
// this process's id and the target's file name (so its extension, which some writers read):
// ".partial-PID-NAME".
std::string temporary_path(const std::string& target);

// temporary_path(target), after removing from the target's folder the partial files whose writers
// no longer run (a run killed with SIGKILL cannot remove its own; a live writer's is kept).
std::string begin_partial(const std::string& target);

// Removes from `folder` the ".partial-PID-*" files whose process PID no longer exists; returns how
// many. (A PID reused since by an unrelated process keeps its file until that process ends.)
int remove_stale_partials(const std::string& folder);

// Writes a whole string atomically.
void write_file_atomic(const std::string& path, const std::string& contents);

}  // namespace dg
