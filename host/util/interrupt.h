// Ctrl-C and SIGTERM set a flag that long loops poll; they then throw dg::Error(Interrupted), so
// outputs in progress are removed by their owners instead of being left half-written.
#pragma once

namespace dg {
void install_interrupt_handler();
bool interrupted();
void throw_if_interrupted();  // throws dg::Error(Interrupted)
}  // namespace dg
