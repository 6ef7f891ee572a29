// dancegraph graph DIR|FILE... -o lib.dgraph
#include <algorithm>
#include <cstdio>

#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/dist/mpi_share.h"
#include "compute/devices.h"
#include "host/graph/graph_file.h"
#include "host/util/error.h"
#include "host/util/progress.h"
#include "host/util/stopwatch.h"

namespace dg::cli {

namespace {

// The GPU of an MPI rank: the hardware GPUs in turn by the rank's index on its machine; -1 (the
// backend's own choice) without any.
int gpu_for_local_rank(int local_rank) {
  if (local_rank < 0) return -1;
  try {
    std::vector<int> gpus;
    for (const auto& d : compute::list_devices())
      if (d.hardware && d.has_compute_queue) gpus.push_back(d.index);
    return gpus.empty() ? -1 : gpus[static_cast<size_t>(local_rank) % gpus.size()];
  } catch (const Error&) {
    return -1;  // no Vulkan driver: the CPU backend
  }
}

// "MPI: 2 ranks, tiles 1830/1830, imbalance 1.00": the imbalance is the busiest rank's work over
// the mean (a diagonal tile counts half).
void print_rank_split(const GraphStats& s, FILE* out) {
  std::string list;
  for (int64_t t : s.tiles_per_rank) list += (list.empty() ? "" : "/") + std::to_string(t);
  std::fprintf(out, "MPI: %zu ranks, tiles %s, imbalance %.2f\n", s.tiles_per_rank.size(), list.c_str(), s.rank_imbalance);
}

}  // namespace

int cmd_graph(const std::vector<std::string>& args) {
  MotionParams mp;
  GraphParams gp;
  BackendParams bp;
  ArgParser p("graph", "graph DIR|FILE.bvh... -o LIB.dgraph [options]",
              "Build the motion graph of a set of BVH clips and save it (versioned binary, records its source clips).\n"
              "Under `mpirun -n R` the similarity tiles are shared among R processes and rank 0 writes the same file.");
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
  // Under mpirun every rank runs this; each picks its own GPU by its index on its machine.
  const auto share = mpi_share_from_environment();
  const bool ranks = share && share->size() > 1, root = !share || share->rank() == 0;
  compute::BackendOptions bo = bp.options();
  if (share && bo.device < 0) bo.device = gpu_for_local_rank(mpi_local_rank());
  try {
    auto backend = compute::make_backend(bo);
    Stopwatch watch;
    MotionLibrary lib = load_library(p.positional(), mp, !root);
    const double t_load = watch.lap();
    ProgressReporter progress(p.has("quiet") || !root);
    MotionGraph g = build_motion_graph(std::move(lib), gp, mp, *backend, progress.fn(), share.get());
    if (g.stats.worker) return 0;  // rank 0 writes the graph and reports
    save_motion_graph(p.get("o"), g);
    std::printf("motion analysis: %.2f s\n", t_load);
    if (ranks) print_rank_split(g.stats, stdout);
    print_graph_stats(g, stdout);
    std::printf("wrote %s\n", p.get("o").c_str());
  } catch (const Error& e) {
    if (!ranks) throw;
    // One rank's error must not leave the others waiting in a collective forever.
    std::fprintf(stderr, "dancegraph graph (rank %d): error: %s\n", share->rank(), e.what());
    mpi_abort_all(e.exit_code());
  }
  return 0;
}

}  // namespace dg::cli
