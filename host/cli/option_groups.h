// The option groups that several subcommands share, in one place: the compute backend, motion
// analysis, and the outputs of dance and demo. Each group's numbers, choices and switches are
// declared parameters; the paths and names are options.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/cli/args.h"
#include "host/graph/motion_graph.h"
#include "host/motion/motion.h"
#include "host/pipeline/dance_pipeline.h"

namespace dg::cli {

std::string default_data_dir();  // $DANCEGRAPH_DATA, else ../shared/data if present, else ""

// --backend auto|cpu|vulkan, --device N.
struct BackendParams {
  std::string backend = "auto";
  int device = -1;
  static const std::vector<ParamDecl<BackendParams>>& params();
  compute::BackendOptions options() const;
};
void add_backend_options(ArgParser& p, BackendParams& bp);

// The motion-analysis parameters and --mapping FILE.
void add_motion_options(ArgParser& p, MotionParams& mp);
void apply_motion_options(const ArgParser& p, MotionParams& mp);
void print_graph_stats(const MotionGraph& g, FILE* out);

// The outputs of dance and demo (-o, --bvh, --report, --plot, --frames), the render and video
// parameters, the colours, --quiet and --no-timing.
void add_output_options(ArgParser& p, DanceRequest& req);
void apply_output_options(const ArgParser& p, DanceRequest& req);
void print_dance_summary(const DanceResult& r, const DanceRequest& req);

}  // namespace dg::cli
