// Temporary: subcommands whose modules are not in yet.
#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/cli/conformance_inputs.h"
namespace dg::cli {
int cmd_demo(const std::vector<std::string>&) { throw usage_error("demo: not built yet"); }
}  // namespace dg::cli
namespace dg {
std::vector<RealInput> conformance_real_inputs(const std::string&, bool) { return {}; }
}
