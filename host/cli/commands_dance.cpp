// dancegraph dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh] [--report] [--plot]
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/cli/dance_pipeline.h"

namespace dg::cli {

void add_output_options(ArgParser& p) {
  p.option("o", "OUT.mp4", "write the music video (H.264 + AAC, MP4)");
  p.option("bvh", "OUT.bvh", "write the dance as BVH on the library's first skeleton");
  p.option("report", "OUT.json", "write the JSON report (segments, features, scores, time per stage)");
  p.option("plot", "OUT.png", "write the feature plot (beat vs keyframe, intensities)");
  p.option("frames", "DIR", "write the video frames as PNG files");
  p.option("width", "PX", "video width", "1280");
  p.option("height", "PX", "video height", "720");
  p.option("crf", "N", "H.264 quality (lower is better)", "20");
  p.option("preset", "NAME", "x264 preset", "veryfast");
  p.option("color-body", "COLOR", "torso and head colour (#rrggbb or r,g,b)");
  p.option("color-left", "COLOR", "left limbs colour");
  p.option("color-right", "COLOR", "right limbs colour");
  p.option("color-floor", "COLOR", "floor colour");
  p.flag("rhythm-only", "ignore intensity: choose by the beat score alone (the paper's Fig. 8 comparison)");
  p.flag("random-walk", "walk the same graph at random (baseline)");
  p.flag("quiet", "no progress or warnings on stderr");
  p.flag("no-timing", "leave the time per stage out of the report (which is then byte-identical across runs)");
}

void apply_output_options(const ArgParser& p, DanceRequest& req) {
  req.out.mp4 = p.get("o");
  req.out.bvh = p.get("bvh");
  req.out.report = p.get("report");
  req.out.plot = p.get("plot");
  req.out.frames_dir = p.get("frames");
  req.render.width = p.get_int("width", 64, 7680);
  req.render.height = p.get_int("height", 64, 4320);
  if (req.render.width % 2 || req.render.height % 2) throw usage_error("--width and --height must be even");
  req.video.crf = p.get_int("crf", 0, 51);
  req.video.preset = p.get("preset");
  static const char* presets[] = {"ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow"};
  bool ok = false;
  for (auto* s : presets) ok |= req.video.preset == s;
  if (!ok) throw usage_error("--preset: '" + req.video.preset + "' is not an x264 preset");
  if (auto c = p.maybe("color-body")) req.render.body = parse_color(*c, "color-body");
  if (auto c = p.maybe("color-left")) req.render.left = parse_color(*c, "color-left");
  if (auto c = p.maybe("color-right")) req.render.right = parse_color(*c, "color-right");
  if (auto c = p.maybe("color-floor")) req.render.floor_a = parse_color(*c, "color-floor");
  req.synth.rhythm_only = p.has("rhythm-only");
  req.synth.random_walk = p.has("random-walk");
  if (req.synth.rhythm_only && req.synth.random_walk) throw usage_error("--rhythm-only and --random-walk exclude each other");
  req.quiet = p.has("quiet");
  req.report_timing = !p.has("no-timing");
  // Refuse before any work when an output folder is missing.
  for (const std::string* o : {&req.out.mp4, &req.out.bvh, &req.out.report, &req.out.plot}) {
    if (o->empty()) continue;
    const auto parent = std::filesystem::path(*o).parent_path();
    std::error_code ec;
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw output_error(*o + ": folder " + parent.string() + " does not exist");
    if (std::filesystem::is_directory(*o, ec)) throw output_error(*o + ": is a directory");
  }
}

void print_dance_summary(const DanceResult& r, const DanceRequest& req) {
  const auto& t = r.timing;
  std::printf("song: %s, %.2f s, tempo %.1f BPM, %zu beats, meter %d\n", req.song_name.c_str(), r.music.duration,
              r.music.tempo_bpm, r.music.beats.size(), r.music.meter);
  std::printf("dance: %zu frames at %.0f fps, %zu steps, %zu segments\n", r.frames.size(), r.choreo.fps, r.choreo.steps.size(),
              r.report["segments"].size());
  const auto& q = r.report["quality"];
  std::printf("quality: beats with a keyframe within 50 ms %.3f, beat alignment score %.3f, intensity correlation %.3f\n",
              q["beat_hit_fraction_50ms"].get<double>(), q["beat_alignment_score"].get<double>(),
              q["intensity_correlation"].get<double>());
  std::printf("time per stage:");
  for (auto& [k, v] : t.items()) std::printf(" %s %.2f s;", k.c_str(), v.get<double>());
  std::printf("\n");
  for (const std::string* o : {&req.out.mp4, &req.out.bvh, &req.out.report, &req.out.plot, &req.out.frames_dir})
    if (!o->empty()) std::printf("wrote %s\n", o->c_str());
}

int cmd_dance(const std::vector<std::string>& args) {
  DanceRequest req;
  GraphParams gp;
  ParamTable mt("motion analysis"), gt("motion graph"), st("synthesis"), mut("music analysis");
  gp.describe(gt);
  req.synth.describe(st);
  req.music.describe(mut);
  ArgParser p("dance", "dance --music SONG --motion DIR|FILE.bvh|LIB.dgraph [-o OUT.mp4] [--bvh OUT.bvh] [--report OUT.json] [--plot OUT.png]",
              "Synthesise a dance as long as the song from a motion library, following the music's beats and intensity.");
  p.option("music", "SONG", "the song (any format FFmpeg decodes)");
  p.option("motion", "PATH", "a folder of BVH clips, a BVH file, or a motion graph built by dancegraph graph");
  add_output_options(p);
  add_backend_options(p);
  add_motion_options(p, req.graph.motion_params, mt);
  p.params(gt);
  p.params(st);
  p.params(mut);
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (!p.positional().empty()) throw usage_error("dance: unexpected argument '" + p.positional()[0] + "'");
  if (!p.has("music")) throw usage_error("dance: --music SONG is required");
  if (!p.has("motion")) throw usage_error("dance: --motion DIR|FILE|LIB.dgraph is required");
  apply_output_options(p, req);
  apply_motion_options(p, req.graph.motion_params);
  MotionParams mp = req.graph.motion_params;
  auto backend = compute::make_backend(backend_options(p));

  const std::string song = p.get("music");
  Audio mono = decode_audio(song, req.music.sample_rate, 1);
  req.song_name = song;
  req.analysis_pcm = std::move(mono.samples);
  req.audio_warnings = mono.warnings;
  if (!req.out.mp4.empty()) req.song_audio = decode_audio(song, 0, 0);

  const std::string motion = p.get("motion");
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  if (std::filesystem::path(motion).extension() == ".dgraph") {
    req.graph = load_motion_graph(motion);
    req.seconds_graph = std::chrono::duration<double>(Clock::now() - t0).count();
  } else {
    MotionLibrary lib = load_library({motion}, mp);
    req.seconds_motion = std::chrono::duration<double>(Clock::now() - t0).count();
    t0 = Clock::now();
    req.graph = build_motion_graph(std::move(lib), gp, mp, *backend, {});
    req.seconds_graph = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  if (req.graph.motion_params.fps != mp.fps && p.has("fps"))
    std::fprintf(stderr, "dancegraph dance: note: the graph was built at %.0f fps; using it\n", req.graph.motion_params.fps);
  DanceResult r = run_dance(req, *backend);
  print_dance_summary(r, req);
  return 0;
}

}  // namespace dg::cli
