// Helpers shared by the subcommands.
#pragma once
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/cli/args.h"

namespace dg::cli {

void add_backend_options(ArgParser& p);
compute::BackendOptions backend_options(const ArgParser& p);
std::string default_data_dir();  // $DANCEGRAPH_DATA, else ../shared/data if present, else ""

int cmd_beats(const std::vector<std::string>& args);
int cmd_motion(const std::vector<std::string>& args);
int cmd_graph(const std::vector<std::string>& args);
int cmd_dance(const std::vector<std::string>& args);
int cmd_demo(const std::vector<std::string>& args);

}  // namespace dg::cli

namespace dg {
struct MotionParams;
}
namespace dg::cli {
void add_motion_options(ArgParser& p, MotionParams& mp, ParamTable& table);
void apply_motion_options(const ArgParser& p, MotionParams& mp);
}  // namespace dg::cli

#include <cstdio>
#include "host/graph/motion_graph.h"
#include "host/graph/graph_file.h"
namespace dg::cli {
MotionLibrary load_library(const std::vector<std::string>& inputs, const MotionParams& mp);
void print_graph_stats(const MotionGraph& g, FILE* out);
}  // namespace dg::cli
namespace dg::cli {
struct DanceRequest;
struct DanceResult;
void add_output_options(ArgParser& p);
void apply_output_options(const ArgParser& p, DanceRequest& req);
void print_dance_summary(const DanceResult& r, const DanceRequest& req);
}  // namespace dg::cli
