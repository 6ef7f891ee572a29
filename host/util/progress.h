// The one progress reporter: long stages report (stage, fraction done) through a ProgressFn;
// the reporter prints a line on stderr (redrawn on a terminal, at most every few seconds
// otherwise) with the elapsed time and an estimate of what is left.
#pragma once
#include <functional>
#include <mutex>
#include <string>

#include "host/util/stopwatch.h"

namespace dg {

using ProgressFn = std::function<void(const char* stage, double fraction)>;

class ProgressReporter {
 public:
  // quiet: reports nothing. min_interval: seconds between lines when stderr is not a terminal.
  explicit ProgressReporter(bool quiet, double min_interval = 5.0);
  void report(const char* stage, double fraction);
  // A ProgressFn that reports here (the reporter must outlive it); empty when quiet.
  ProgressFn fn();

 private:
  bool quiet_, tty_;
  double min_interval_;
  Stopwatch total_;
  double last_line_ = -1e30;
  std::string last_stage_;
  std::mutex mu_;
};

}  // namespace dg
