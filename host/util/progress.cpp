#include "host/util/progress.h"

#include <unistd.h>

#include <cstdio>

namespace dg {

ProgressReporter::ProgressReporter(bool quiet, double min_interval)
    : quiet_(quiet), tty_(::isatty(2) != 0), min_interval_(min_interval) {}

void ProgressReporter::report(const char* stage, double fraction) {
  if (quiet_) return;
  std::lock_guard<std::mutex> lock(mu_);
  const double el = total_.seconds();
  const bool done = fraction >= 1.0;
  // A terminal line is redrawn at most ten times a second; a log gets a line every min_interval.
  if (!done && last_stage_ == stage && el - last_line_ < (tty_ ? 0.1 : min_interval_)) return;
  last_line_ = el;
  last_stage_ = stage;
  const double eta = fraction > 0.01 ? el * (1 - fraction) / fraction : 0;
  if (tty_) {
    const int bar = static_cast<int>(30.0 * std::min(1.0, fraction));
    std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%%  elapsed %.0f s  ETA %.0f s ", stage, bar,
                 "##############################", 30 - bar, "", 100 * fraction, el, eta);
    if (done) std::fprintf(stderr, "\n");
  } else {
    std::fprintf(stderr, "%s: %.1f%%, elapsed %.0f s, ETA %.0f s\n", stage, 100 * fraction, el, eta);
  }
}

ProgressFn ProgressReporter::fn() {
  if (quiet_) return {};
  return [this](const char* stage, double fraction) { report(stage, fraction); };
}

}  // namespace dg
