#include "host/util/interrupt.h"

#include <atomic>
#include <csignal>

#include "host/util/error.h"

namespace dg {
namespace {
std::atomic<bool> g_interrupted{false};
void on_signal(int) { g_interrupted = true; }
}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}
bool interrupted() { return g_interrupted.load(); }
void throw_if_interrupted() {
  if (g_interrupted.load()) throw Error(ErrorKind::Interrupted, "interrupted");
}
}  // namespace dg
