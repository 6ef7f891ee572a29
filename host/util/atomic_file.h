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
  const std::string& temp_path() const { return temp_; }
  void close_stream();  // for writers (libavformat) that open temp_path() themselves
  void commit();        // flush, fsync, rename; throws dg::Error(Output) on a full disk etc.

 private:
  std::string target_, temp_;
  FILE* file_ = nullptr;
  bool committed_ = false;
};

// Writes a whole string atomically.
void write_file_atomic(const std::string& path, const std::string& contents);

}  // namespace dg
