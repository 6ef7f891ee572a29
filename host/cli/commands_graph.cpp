// dancegraph graph DIR|FILE... -o lib.dgraph
#include <cstdio>

#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/graph/graph_file.h"
#include "host/util/error.h"
#include "host/util/progress.h"
#include "host/util/stopwatch.h"

namespace dg::cli {

int cmd_graph(const std::vector<std::string>& args) {
  MotionParams mp;
  GraphParams gp;
  BackendParams bp;
  ArgParser p("graph", "graph DIR|FILE.bvh... -o LIB.dgraph [options]",
              "Build the motion graph of a set of BVH clips and save it (versioned binary, records its source clips).");
  p.option("o", "FILE", "output graph file (.dgraph)");
  p.flag("quiet", "no progress on stderr");
  add_backend_options(p, bp);
  add_motion_options(p, mp);
  p.params(bind_params("motion graph", gp));
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (p.positional().empty()) throw usage_error("graph: expected BVH files or folders");
  if (!p.has("o")) throw usage_error("graph: -o LIB.dgraph is required");
  apply_motion_options(p, mp);
  auto backend = compute::make_backend(bp.options());
  Stopwatch watch;
  MotionLibrary lib = load_library(p.positional(), mp);
  const double t_load = watch.lap();
  ProgressReporter progress(p.has("quiet"));
  MotionGraph g = build_motion_graph(std::move(lib), gp, mp, *backend, progress.fn());
  save_motion_graph(p.get("o"), g);
  std::printf("motion analysis: %.2f s\n", t_load);
  print_graph_stats(g, stdout);
  std::printf("wrote %s\n", p.get("o").c_str());
  return 0;
}

}  // namespace dg::cli
