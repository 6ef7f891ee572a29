// dancegraph dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh] [--gltf] [--report] [--plot]
#include <cstdio>

#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/util/error.h"
#include "host/util/interrupt.h"

namespace dg::cli {

int cmd_dance(const std::vector<std::string>& args) {
  DanceRequest req;
  GraphParams gp;
  MotionParams mp;
  BackendParams bp;
  ArgParser p("dance", "dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh OUT.bvh] [--gltf OUT.glb] [--report OUT.json] [--plot OUT.png|.svg]",
              "Synthesise a dance as long as the song from a motion library, following the music's beats and intensity.");
  p.option("music", "SONG", "the song (any format FFmpeg decodes)");
  p.option("motion", "PATH", "a folder of BVH clips, a BVH file, or a motion graph built by dancegraph graph");
  add_output_options(p, req);
  add_backend_options(p, bp);
  add_motion_options(p, mp);
  p.params(bind_params("motion graph", gp));
  p.params(bind_params("synthesis", req.synth));
  p.params(bind_params("foot cleanup", req.foot));
  p.params(bind_params("music analysis", req.music));
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (!p.positional().empty()) throw usage_error("dance: unexpected argument '" + p.positional()[0] + "'");
  if (!p.has("music")) throw usage_error("dance: --music SONG is required");
  if (!p.has("motion")) throw usage_error("dance: --motion DIR|FILE|LIB.dgraph is required");
  apply_output_options(p, req);
  apply_motion_options(p, mp);
  auto backend = compute::make_backend(bp.options());
  load_dance_inputs(req, p.get("music"), p.get("motion"), gp, mp, *backend);
  if (req.graph.motion_params.fps != mp.fps && p.given("fps"))
    std::fprintf(stderr, "dancegraph dance: note: the graph was built at %.0f fps; using it\n", req.graph.motion_params.fps);
  DanceResult r = run_dance(req, *backend);
  print_dance_summary(r, req);
  return 0;
}

}  // namespace dg::cli
