// dancegraph demo [-o demo.mp4]: the whole pipeline on the embedded song and motion library.
#include <cstdio>
#include <filesystem>

#include "assets/demo_song.h"
#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/pipeline/demo.h"
#include "host/util/error.h"
#include "host/util/stopwatch.h"

namespace dg::cli {

namespace {

// The video defaults to demo.mp4; the other outputs sit beside it unless named.
std::string default_outputs(DanceOutputs& out) {
  namespace fs = std::filesystem;
  if (out.mp4.empty()) out.mp4 = "demo.mp4";
  const fs::path stem = fs::path(out.mp4).replace_extension();
  if (out.bvh.empty()) out.bvh = stem.string() + ".bvh";
  if (out.gltf.empty()) out.gltf = stem.string() + ".glb";
  if (out.report.empty()) out.report = stem.string() + ".json";
  if (out.plot.empty()) out.plot = stem.string() + ".png";
  return stem.string() + ".wav";
}

}  // namespace

int cmd_demo(const std::vector<std::string>& args) {
  DanceRequest req;
  GraphParams gp;
  BackendParams bp;
  ArgParser p("demo", "demo [-o demo.mp4] [options]",
              "Render the embedded demo: a song synthesised by the project (120 BPM, 4/4, a chord change per bar,\n"
              "a quiet and a loud half) danced by a library of primitive motions made of minimum-jerk key poses.\n"
              "Writes the video and, beside it, the song (.wav), the dance (.bvh and .glb), the report (.json) and the plot (.png).");
  add_output_options(p, req);
  add_backend_options(p, bp);
  p.params(bind_params("motion graph", gp));
  p.params(bind_params("synthesis", req.synth));
  p.params(bind_params("foot cleanup", req.foot));
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (!p.positional().empty()) throw usage_error("demo: unexpected argument '" + p.positional()[0] + "'");
  apply_output_options(p, req);
  const std::string wav = default_outputs(req.out);
  auto backend = compute::make_backend(bp.options());

  // The song goes through the same decoding path as any user's file.
  const assets::DemoSong song = assets::make_demo_song();
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  Audio mono = decode_audio(wav, req.music.sample_rate, 1);
  req.song_name = wav;
  req.library_name = "the demo library";
  req.analysis_pcm = std::move(mono.samples);
  req.audio_track_path = wav;
  const Audio source = decode_audio(wav, 0, 0);
  req.loudness = measure_loudness(source.samples, source.sample_rate, source.channels, wav);

  Stopwatch watch;
  MotionParams mp;
  MotionLibrary lib = demo_library(mp);
  req.seconds_motion = watch.lap();
  req.graph = build_motion_graph(std::move(lib), gp, mp, *backend, {});
  req.seconds_graph = watch.lap();
  req.extra_report["demo_song"] = {{"tempo_bpm", song.tempo_bpm}, {"meter", song.meter}, {"beats_s", song.beats},
                                   {"downbeats_s", song.downbeats}, {"quiet_until_s", song.quiet_until}};
  print_graph_stats(req.graph, stdout);
  DanceResult r = run_dance(req, *backend);
  print_dance_summary(r, req);
  std::printf("wrote %s\nthe demo video is %s\n", wav.c_str(), std::filesystem::absolute(req.out.mp4).string().c_str());
  return 0;
}

}  // namespace dg::cli
