#include "host/cli/commands.h"

#include <functional>
#include <map>

#include "host/cli/subcommands.h"
#include "host/util/error.h"

namespace dg::cli {

namespace {

using Command = std::function<int(const std::vector<std::string>&)>;

const std::map<std::string, Command>& commands() {
  static const std::map<std::string, Command> table = {
      {"devices", cmd_devices}, {"conformance", cmd_conformance}, {"beats", cmd_beats}, {"motion", cmd_motion},
      {"graph", cmd_graph},     {"dance", cmd_dance},             {"demo", cmd_demo},
  };
  return table;
}

}  // namespace

bool is_command(const std::string& name) { return commands().count(name) > 0; }

int run_command(const std::string& name, const std::vector<std::string>& args) {
  auto it = commands().find(name);
  if (it == commands().end()) throw usage_error("unknown command '" + name + "'");
  return it->second(args);
}

}  // namespace dg::cli
