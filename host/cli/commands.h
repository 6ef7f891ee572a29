#pragma once
#include <string>
#include <vector>

namespace dg::cli {

bool is_command(const std::string& name);
int run_command(const std::string& name, const std::vector<std::string>& args);  // throws dg::Error
void install_interrupt_handler();
bool interrupted();  // set by SIGINT/SIGTERM; long loops poll it and throw Interrupted

}  // namespace dg::cli
