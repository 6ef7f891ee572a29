// dancegraph dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh] [--report] [--plot]
#include <cstdio>
#include <filesystem>

#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/graph/graph_file.h"
#include "host/util/error.h"
#include "host/util/interrupt.h"
#include "host/util/stopwatch.h"

namespace dg::cli {

namespace {

// The song: the analysis reads it from its file in streaming passes (its loudness on the
// source's own channels and rate, as `beats` measures it), and so does the video's muxer.
void load_song(DanceRequest& req, const std::string& song) {
  req.song_name = song;
  req.song_path = song;
  req.audio_track_path = song;
  probe_audio(song);  // an unreadable song fails now, not after the motion is loaded
}

// A .dgraph is loaded; clips or folders are analysed and built into a graph.
void load_motion(DanceRequest& req, const std::string& motion, const GraphParams& gp, const MotionParams& mp,
                 compute::Backend& backend) {
  Stopwatch watch;
  if (std::filesystem::path(motion).extension() == ".dgraph") {
    req.graph = load_motion_graph(motion);
    req.seconds_graph = watch.lap();
    return;
  }
  MotionLibrary lib = load_library({motion}, mp);
  req.seconds_motion = watch.lap();
  throw_if_interrupted();
  req.graph = build_motion_graph(std::move(lib), gp, mp, backend, {});
  req.seconds_graph = watch.lap();
}

}  // namespace

int cmd_dance(const std::vector<std::string>& args) {
  DanceRequest req;
  GraphParams gp;
  MotionParams mp;
  BackendParams bp;
  ArgParser p("dance", "dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh OUT.bvh] [--report OUT.json] [--plot OUT.png]",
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
  load_song(req, p.get("music"));
  throw_if_interrupted();
  load_motion(req, p.get("motion"), gp, mp, *backend);
  std::filesystem::path motion = p.get("motion");
  if (motion.filename().empty()) motion = motion.parent_path();  // a folder given as DIR/
  req.library_name = motion.filename().string();
  if (req.graph.motion_params.fps != mp.fps && p.given("fps"))
    std::fprintf(stderr, "dancegraph dance: note: the graph was built at %.0f fps; using it\n", req.graph.motion_params.fps);
  DanceResult r = run_dance(req, *backend);
  print_dance_summary(r, req);
  return 0;
}

}  // namespace dg::cli
