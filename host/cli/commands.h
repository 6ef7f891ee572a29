#pragma once
#include <string>
#include <vector>

namespace dg::cli {

bool is_command(const std::string& name);
int run_command(const std::string& name, const std::vector<std::string>& args);  // throws dg::Error

}  // namespace dg::cli
