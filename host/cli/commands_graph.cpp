// dancegraph graph DIR|FILE... -o lib.dgraph
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/graph/motion_graph.h"

namespace dg::cli {

MotionLibrary load_library(const std::vector<std::string>& inputs, const MotionParams& mp) {
  MotionLibrary lib;
  for (auto& f : find_bvh_files(inputs)) {
    MotionClip c = load_motion_clip(f, mp);
    for (auto& w : c.warnings) std::fprintf(stderr, "dancegraph: warning: %s\n", w.c_str());
    lib.clips.push_back(std::move(c));
  }
  lib.index();
  return lib;
}

void print_graph_stats(const MotionGraph& g, FILE* out) {
  const auto& s = g.stats;
  std::fprintf(out, "motion graph: %zu clips, %lld frames at %.0f fps\n", g.library.clips.size(), (long long)s.frames, g.motion_params.fps);
  std::fprintf(out, "  candidate transitions (local maxima above %.3g): %lld; too fast for the data's angular speeds: %lld\n",
               g.params.threshold, (long long)s.candidates, (long long)s.too_fast);
  std::fprintf(out, "  kept transitions: %lld; largest strongly connected component: %lld frames (dropped %lld frames, %lld transitions)\n",
               (long long)s.kept, (long long)s.component_frames, (long long)s.dropped_frames, (long long)s.dropped_transitions);
  std::fprintf(out, "  time: similarity %.2f s (%.1f GFLOP/s on %s), transitions %.2f s, pruning %.2f s\n", s.seconds_similarity,
               s.gflops, s.backend.c_str(), s.seconds_transitions, s.seconds_prune);
}

int cmd_graph(const std::vector<std::string>& args) {
  MotionParams mp;
  GraphParams gp;
  ParamTable mt("motion analysis"), gt("motion graph");
  gp.describe(gt);
  ArgParser p("graph", "graph DIR|FILE.bvh... -o LIB.dgraph [options]",
              "Build the motion graph of a set of BVH clips and save it (versioned binary, records its source clips).");
  p.option("o", "FILE", "output graph file (.dgraph)");
  p.flag("quiet", "no progress on stderr");
  add_backend_options(p);
  add_motion_options(p, mp, mt);
  p.params(gt);
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (p.positional().empty()) throw usage_error("graph: expected BVH files or folders");
  if (!p.has("o")) throw usage_error("graph: -o LIB.dgraph is required");
  apply_motion_options(p, mp);
  auto backend = compute::make_backend(backend_options(p));
  auto t0 = std::chrono::steady_clock::now();
  MotionLibrary lib = load_library(p.positional(), mp);
  const double t_load = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ProgressReporter progress(p.has("quiet"));
  MotionGraph g = build_motion_graph(std::move(lib), gp, mp, *backend, progress.fn());
  save_motion_graph(p.get("o"), g);
  std::printf("motion analysis: %.2f s\n", t_load);
  print_graph_stats(g, stdout);
  std::printf("wrote %s\n", p.get("o").c_str());
  return 0;
}

}  // namespace dg::cli
