// dancegraph demo [-o demo.mp4]: the whole pipeline on the embedded song and motion library.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/cli/dance_pipeline.h"

namespace dg::cli {

MotionLibrary demo_library(const MotionParams& mp) {
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) {
    const std::string text = format_bvh(c.bvh);
    lib.clips.push_back(make_motion_clip(c.bvh, c.name + ".bvh", fnv1a(text.data(), text.size()), mp));
  }
  lib.index();
  return lib;
}

int cmd_demo(const std::vector<std::string>& args) {
  DanceRequest req;
  GraphParams gp;
  ParamTable gt("motion graph"), st("synthesis");
  gp.describe(gt);
  req.synth.describe(st);
  ArgParser p("demo", "demo [-o demo.mp4] [options]",
              "Render the embedded demo: a song synthesised by the project (120 BPM, 4/4, a chord change per bar,\n"
              "a quiet and a loud half) danced by a library of primitive motions made of minimum-jerk key poses.\n"
              "Writes the video and, beside it, the song (.wav), the dance (.bvh), the report (.json) and the plot (.png).");
  add_output_options(p);
  add_backend_options(p);
  p.params(gt);
  p.params(st);
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (!p.positional().empty()) throw usage_error("demo: unexpected argument '" + p.positional()[0] + "'");
  apply_output_options(p, req);
  // The video defaults to demo.mp4; the other outputs sit beside it unless named.
  namespace fs = std::filesystem;
  if (req.out.mp4.empty()) req.out.mp4 = "demo.mp4";
  const fs::path stem = fs::path(req.out.mp4).replace_extension();
  if (req.out.bvh.empty()) req.out.bvh = stem.string() + ".bvh";
  if (req.out.report.empty()) req.out.report = stem.string() + ".json";
  if (req.out.plot.empty()) req.out.plot = stem.string() + ".png";
  auto backend = compute::make_backend(backend_options(p));

  // The song goes through the same decoding path as any user's file.
  const assets::DemoSong song = assets::make_demo_song();
  const std::string wav = stem.string() + ".wav";
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  Audio mono = decode_audio(wav, req.music.sample_rate, 1);
  req.song_name = wav;
  req.analysis_pcm = std::move(mono.samples);
  req.song_audio = decode_audio(wav, 0, 0);

  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  MotionParams mp;
  MotionLibrary lib = demo_library(mp);
  req.seconds_motion = std::chrono::duration<double>(Clock::now() - t0).count();
  t0 = Clock::now();
  req.graph = build_motion_graph(std::move(lib), gp, mp, *backend, {});
  req.seconds_graph = std::chrono::duration<double>(Clock::now() - t0).count();
  req.extra_report["demo_song"] = {{"tempo_bpm", song.tempo_bpm}, {"meter", song.meter}, {"beats_s", song.beats},
                                   {"downbeats_s", song.downbeats}, {"quiet_until_s", song.quiet_until}};
  print_graph_stats(req.graph, stdout);
  DanceResult r = run_dance(req, *backend);
  print_dance_summary(r, req);
  std::printf("wrote %s\nthe demo video is %s\n", wav.c_str(), fs::absolute(req.out.mp4).string().c_str());
  return 0;
}

}  // namespace dg::cli
