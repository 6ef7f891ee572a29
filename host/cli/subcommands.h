// The subcommands, one file each; commands.cpp holds the table that names them.
#pragma once
#include <string>
#include <vector>

namespace dg::cli {

int cmd_beats(const std::vector<std::string>& args);
int cmd_motion(const std::vector<std::string>& args);
int cmd_graph(const std::vector<std::string>& args);
int cmd_dance(const std::vector<std::string>& args);
int cmd_demo(const std::vector<std::string>& args);
int cmd_devices(const std::vector<std::string>& args);
int cmd_conformance(const std::vector<std::string>& args);

}  // namespace dg::cli
