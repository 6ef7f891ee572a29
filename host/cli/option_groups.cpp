#include "host/cli/option_groups.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "host/util/error.h"
#include "host/util/interrupt.h"

namespace dg::cli {

std::string default_data_dir() {
  if (const char* env = std::getenv("DANCEGRAPH_DATA")) return env;
  for (const char* c : {"../shared/data", "../../shared/data", "../../../shared/data"})
    if (std::filesystem::exists(std::string(c) + "/README.md")) return c;
  return {};
}

// ---- backend -----------------------------------------------------------------------------

const std::vector<ParamDecl<BackendParams>>& BackendParams::params() {
  static const std::vector<ParamDecl<BackendParams>> table = {
      {"backend", "", 0, 0, &BackendParams::backend,
       "compute backend; auto picks Vulkan only on a hardware GPU (a software one is slower than the CPU path)",
       {"auto", "cpu", "vulkan"}},
      {"device", "", -1, 64, &BackendParams::device, "Vulkan device index (see dancegraph devices; -1: the best one)"},
  };
  return table;
}

compute::BackendOptions BackendParams::options() const {
  compute::BackendOptions o;
  o.choice = compute::parse_backend_choice(backend);
  o.device = device;
  return o;
}

void add_backend_options(ArgParser& p, BackendParams& bp) { p.params(bind_params("compute backend", bp)); }

// ---- motion ------------------------------------------------------------------------------

void add_motion_options(ArgParser& p, MotionParams& mp) {
  p.option("mapping", "FILE", "JSON object mapping model joints to BVH joint names (overrides the automatic mapping)");
  p.params(bind_params("motion analysis", mp));
}

void apply_motion_options(const ArgParser& p, MotionParams& mp) {
  if (auto m = p.maybe("mapping")) mp.mapping = read_mapping_file(*m);
}

void print_graph_stats(const MotionGraph& g, FILE* out) {
  const auto& s = g.stats;
  std::fprintf(out, "motion graph: %zu clips, %lld frames at %.0f fps\n", g.library.clips.size(), (long long)s.frames, g.motion_params.fps);
  std::fprintf(out, "  candidate transitions (local maxima above %.3g): %lld; of those examined (each frame's most similar first, "
               "until max-out are feasible), too fast for the data's speeds: %lld, feet planted apart: %lld\n",
               g.params.threshold, (long long)s.candidates, (long long)s.too_fast, (long long)s.stance_mismatch);
  std::fprintf(out, "  kept transitions: %lld; largest strongly connected component: %lld frames (dropped %lld frames, %lld transitions)\n",
               (long long)s.kept, (long long)s.component_frames, (long long)s.dropped_frames, (long long)s.dropped_transitions);
  std::fprintf(out, "  time: similarity %.2f s (%.1f GFLOP/s on %s), transitions %.2f s, pruning %.2f s\n", s.seconds_similarity,
               s.gflops, s.backend.c_str(), s.seconds_transitions, s.seconds_prune);
  if (s.fused)
    std::fprintf(out, "  fused candidates on the device: device %.2f s (timestamps), host waited %.2f s, merged %.2f s (overlapped)\n",
                 s.seconds_device, s.seconds_waiting, s.seconds_merging);
}

// ---- outputs of dance and demo -------------------------------------------------------------

void add_output_options(ArgParser& p, DanceRequest& req) {
  p.option("o", "OUT.mp4", "write the music video (H.264 + AAC, MP4)");
  p.option("bvh", "OUT.bvh", "write the dance as BVH on the library's first skeleton (or on --skeleton)");
  p.option("gltf", "OUT.glb|OUT.gltf", "write the dance as glTF 2.0 (the skeleton animated, with a stick figure skinned to it)");
  p.option("skeleton", "RIG.bvh|.glb|.fbx|.dae", "put the BVH and glTF dance on this skeleton (its names, hierarchy, offsets and rest pose), scaled to its height; a skinned glTF model keeps its mesh in the glTF output; FBX, COLLADA and other formats through Assimp");
  p.option("skeleton-mapping", "FILE.json", "the rig's body-model mapping overrides, as --mapping for the library");
  p.option("report", "OUT.json", "write the JSON report (segments, features, scores, time per stage)");
  p.option("plot", "OUT.png|OUT.svg", "write the feature plot (beat vs keyframe, intensities), as PNG or SVG by extension");
  p.option("frames", "DIR", "write the video frames as PNG files");
  p.option("color-body", "COLOR", "torso and head colour (#rrggbb or r,g,b)");
  p.option("color-left", "COLOR", "left limbs colour");
  p.option("color-right", "COLOR", "right limbs colour");
  p.option("color-floor", "COLOR", "floor colour");
  p.flag("quiet", "no progress or warnings on stderr");
  p.flag("no-timing", "leave the time per stage out of the report (which is then byte-identical across runs)");
  p.flag("no-report-frames", "leave the per-frame arrays out of the report (features, the music's grid, momentary loudness: about 160 bytes a frame, 50 MB for a three-hour song); the figures, segments and steps stay");
  p.params(bind_params("render", req.render));
  p.params(bind_params("video", req.video));
}

void apply_output_options(const ArgParser& p, DanceRequest& req) {
  req.out.mp4 = p.get("o");
  req.out.bvh = p.get("bvh");
  req.out.gltf = p.get("gltf");
  if (p.has("skeleton")) {
    if (req.out.bvh.empty() && req.out.gltf.empty()) throw usage_error("--skeleton needs --bvh or --gltf: it is the skeleton they carry");
    MotionParams rig_params;
    if (p.has("skeleton-mapping")) rig_params.mapping = read_mapping_file(p.get("skeleton-mapping"));
    req.rig = load_rig(p.get("skeleton"), rig_params);
  } else if (p.has("skeleton-mapping")) {
    throw usage_error("--skeleton-mapping needs --skeleton");
  }
  req.out.report = p.get("report");
  req.out.plot = p.get("plot");
  req.out.frames_dir = p.get("frames");
  if (auto c = p.maybe("color-body")) req.render.body = parse_color(*c, "color-body");
  if (auto c = p.maybe("color-left")) req.render.left = parse_color(*c, "color-left");
  if (auto c = p.maybe("color-right")) req.render.right = parse_color(*c, "color-right");
  if (auto c = p.maybe("color-floor")) req.render.floor_a = parse_color(*c, "color-floor");
  req.quiet = p.has("quiet");
  req.report_timing = !p.has("no-timing");
  req.report_frames = !p.has("no-report-frames");
  check_outputs(req.out);
}

void print_dance_summary(const DanceResult& r, const DanceRequest& req) {
  const auto& t = r.timing;
  std::printf("song: %s, %.2f s, tempo %.1f BPM, %zu beats, meter %d\n", req.song_name.c_str(), r.music.duration,
              r.music.tempo_bpm, r.music.beats.size(), r.music.meter);
  std::printf("dance: %zu frames at %.0f fps, %zu steps, %zu segments\n", r.frames.size(), r.choreo.fps, r.choreo.steps.size(),
              r.report["segments"].size());
  const DanceQuality& q = r.quality;
  const MotionFigures& lib = r.library_figures;
  std::printf("quality: beats with a keyframe within 50 ms %.3f, beat alignment score %.3f, intensity correlation %.3f, "
              "%d of %d keyframes snapped to beats (speed within x%.2f)\n",
              q.beat_hit_fraction, q.beat_alignment, q.intensity_correlation, r.snap.snapped, r.snap.keyframes, r.snap.max_rate);
  std::printf("motion: energy %.2f h/s (library %.2f), still %.2f (library %.2f), repeats %.2f (library %.2f), "
              "loud/quiet third %.2f/%.2f h/s, significant-beat alignment %.3f (shifted %.3f)\n",
              q.figures.energy, lib.energy, q.figures.still_fraction, lib.still_fraction, q.figures.repeat_fraction,
              lib.repeat_fraction, q.energy_loud, q.energy_quiet, q.beat_alignment_significant, q.beat_alignment_shifted);
  std::printf("feet: slide %.2f h/s on the floor (library %.2f; its frames this dance plays %.2f), %d contacts locked, "
              "largest correction %.1f cm, an ankle %.1f cm at most under where it rests (library's deepest clip %.1f), "
              "root speed p99.9 %.2f h/s (library's largest %.2f), ankle acceleration p99.9 %.0f h/s^2 (library's largest %.0f), "
              "PFC %.2f (library clips %.2f)\n",
              q.figures.foot_slide, lib.foot_slide, r.played_frames_slide, r.footplant.contacts, 100 * r.footplant.max_correction_m,
              100 * q.figures.foot_sink * q.figures.body_height, 100 * lib.foot_sink * lib.body_height,
              q.figures.root_speed_p999, lib.root_speed_p999, q.figures.ankle_accel_p999, lib.ankle_accel_p999, q.figures.pfc, lib.pfc);
  std::printf("time per stage:");
  for (auto& [k, v] : t.items()) std::printf(" %s %.2f s;", k.c_str(), v.get<double>());
  std::printf("\n");
  for (const std::string* o : {&req.out.mp4, &req.out.bvh, &req.out.gltf, &req.out.report, &req.out.plot, &req.out.frames_dir})
    if (!o->empty()) std::printf("wrote %s\n", o->c_str());
}

}  // namespace dg::cli
