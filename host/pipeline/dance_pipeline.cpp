#include "host/pipeline/dance_pipeline.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "host/graph/graph_file.h"
#include "host/io/gltf_rig.h"
#include "host/io/model_rig.h"
#include "host/pipeline/report.h"
#include "host/synth/bvh_export.h"
#include "host/synth/gltf_export.h"
#include "host/synth/quality.h"
#include "host/util/atomic_file.h"
#include "host/util/error.h"
#include "host/util/interrupt.h"
#include "host/util/progress.h"
#include "host/util/stopwatch.h"
#include "render/plot.h"
#include "render/render_video.h"

namespace dg {

namespace {

void print_warnings(const std::vector<std::string>& warnings) {
  for (auto& w : warnings) std::fprintf(stderr, "dancegraph: warning: %s\n", w.c_str());
}

void analyse_music_stage(DanceRequest& req, DanceResult& res, compute::Backend& backend) {
  res.music = req.song_path.empty()
                  ? analyze_music(req.analysis_pcm, req.music, backend, req.song_name, req.loudness ? &*req.loudness : nullptr)
                  : analyze_music_file(req.song_path, req.music, backend);
  res.music.warnings.insert(res.music.warnings.begin(), req.audio_warnings.begin(), req.audio_warnings.end());
  if (!req.quiet) print_warnings(res.music.warnings);
}

void synthesis_stage(DanceRequest& req, DanceResult& res, compute::Backend& backend) {
  res.choreo = synthesize(req.graph, res.music, req.synth, backend);
  if (req.quiet) return;
  print_warnings(res.choreo.warnings);
  if (res.choreo.any_truncated)
    std::fprintf(stderr, "dancegraph: note: the path bound (--max-paths %d) sampled paths in some steps (see the report)\n",
                 req.synth.max_paths);
}

// The chosen hand stops onto the beats: the poses, their contacts and the motion features along
// them, warped alike. The random walk, a baseline without beat matching, is left as it walks (a
// reach of 0: its keyframes are counted, none moved). The poses are made as the warp reads them,
// so neither the unwarped dance nor its link directions are ever held.
void beat_snap_stage(const DanceRequest& req, DanceResult& res) {
  const double reach = req.synth.random_walk ? 0.0 : req.synth.beat_snap;
  const double root_limit = reach > 0 ? library_root_speed_limit(req.graph.library) : 0.0;
  res.snap = beat_snap(req.graph, res.choreo, res.music.beats, res.music.asc_beat, reach, req.synth.beat_snap_rate, root_limit);
  res.frames = warp_frames(PoseStream(req.graph, res.choreo), res.snap, dance_frame_store(req.synth.hold_frames_s, res.choreo.fps));
  if (res.snap.identity()) return;
  res.contacts = warp_contacts(res.contacts, res.snap);
  Choreography& ch = res.choreo;
  ch.mc_stop = warp_feature(ch.mc_stop, res.snap);
  ch.mc_intensity = warp_feature(ch.mc_intensity, res.snap);
  ch.mc_intensity_scaled = warp_feature(ch.mc_intensity_scaled, res.snap);
}

// The video and/or the PNG frames; returns the time spent rendering alone.
double render_stage(DanceRequest& req, DanceResult& res) {
  const double fps = res.choreo.fps;
  RenderJob job;
  job.mp4 = req.out.mp4;
  job.frames_dir = req.out.frames_dir;
  job.render = req.render;
  job.render.fps = fps;
  job.video = req.video;
  job.video.width = req.render.width;
  job.video.height = req.render.height;
  job.video.fps = fps;
  // Past the hold bound the video's index is not held either (video.h).
  job.video.fragmented = res.frames.spilled();
  std::unique_ptr<AudioFileReader> track;
  if (!req.out.mp4.empty() && !req.audio_track_path.empty()) {
    track = std::make_unique<AudioFileReader>(req.audio_track_path, 0, 0);
    job.audio = track.get();
  }
  ProgressReporter progress(req.quiet);
  if (!req.quiet)
    job.progress = [&progress](int64_t done, int64_t total) { progress.report("render+encode", double(done) / total); };
  return render_dance(PoseView(res.frames, &OutputFrame::joints), job).render_seconds;
}

// The BVH and glTF files of frames already on `skeleton`. The BVH alone streams its frames; the
// glTF's accessors need the whole motion.
void write_skeleton_outputs(const DanceRequest& req, const MotionClip& skeleton, const FrameStore& frames,
                            double fps) {
  if (req.out.gltf.empty()) return write_retargeted_bvh(req.out.bvh, skeleton, frames, fps);
  const BvhClip dance = retarget_to_bvh(skeleton, frames, fps);
  if (!req.out.bvh.empty()) write_dance_bvh(req.out.bvh, dance);
  // A rig gets the dance on its own model (mesh, skin and rest pose kept); an FBX or COLLADA one
  // through Assimp's glTF conversion of it, written beside the output as a partial file.
  if (req.rig && is_gltf_path(req.rig->path)) {
    write_gltf_on_model(req.out.gltf, dance, req.rig->path);
  } else if (req.rig && is_assimp_model_path(req.rig->path)) {
    struct RemoveOnExit {
      std::string path;
      ~RemoveOnExit() {
        std::error_code ec;
        std::filesystem::remove(path, ec);
      }
    } converted{begin_partial(req.out.gltf + ".model.glb")};
    export_model_as_glb(req.rig->path, converted.path);
    write_gltf_on_model(req.out.gltf, dance, converted.path, req.rig->path);
  } else {
    write_gltf(req.out.gltf, dance, skeleton.mapping.scale);
  }
}

// The BVH and glTF: the dance on the library's first skeleton, or on the user's rig, scaled by the
// ratio of the two skeletons' rest heights (about the floor's origin, so strides scale with the legs).
void export_skeleton_stage(const DanceRequest& req, const DanceResult& res) {
  const MotionClip& skeleton = req.rig ? *req.rig : req.graph.library.clips[0];
  // On the library's skeleton the dance already stands as the cleanup left it (run_dance).
  if (!req.rig) return write_skeleton_outputs(req, skeleton, res.frames, res.choreo.fps);
  FrameStore frames = res.frames;
  const MotionClip& own = req.graph.library.clips[0];
  const double s = req.rig->body_height / rest_body_height(own.skeleton, own.mapping);
  for (size_t i = 0; i < frames.size(); ++i)
    for (auto& p : frames[i].joints) p *= s;
  // A rig's proportions are its own, so its feet land elsewhere: the cleanup runs again on the
  // dance as the rig plays it. (This copy of the poses, 536 B a frame, is what a rig's BVH
  // or glTF costs on top of the dance, in memory or in its own temporary file as the dance's are.)
  if (!req.foot.no_foot_cleanup) {
    play_on_skeleton(skeleton, frames);
    FootplantParams foot = req.foot;
    foot.ankle_accel_limit *= s;  // the rig's feet turn as the scaled dance's
    clean_footplants(frames, res.contacts, res.choreo.fps, foot);
  }
  write_skeleton_outputs(req, skeleton, frames, res.choreo.fps);
}

// The feature plot, titled with the song and the library, with the report's quality figures.
void plot_stage(const DanceRequest& req, const DanceResult& res) {
  FeaturePlot plot;
  const std::string song = std::filesystem::path(req.song_name).filename().string();
  plot.title = song + " danced with " + (req.library_name.empty() ? "the library" : req.library_name) + " (" +
               std::to_string(req.graph.library.clips.size()) + " clips)";
  plot.fps = res.choreo.fps;
  plot.asc_beat = res.choreo.asc_beat.to_vector();
  plot.mc_stop = res.choreo.mc_stop.to_vector();
  plot.asc_intensity = res.choreo.energy_target.to_vector();
  plot.mc_intensity = res.choreo.mc_intensity_scaled.to_vector();
  plot.downbeats_s = res.music.downbeats;
  const DanceQuality& q = res.quality;
  const MotionFigures& lib = res.library_figures;
  char line[160];
  auto add = [&](const char* fmt, auto... v) {
    std::snprintf(line, sizeof line, fmt, v...);
    plot.figures.emplace_back(line);
  };
  add("%.1f BPM, metre %d, %zu beats", res.music.tempo_bpm, res.music.meter, res.music.beats.size());
  add("beat alignment %.2f (shifted beats %.2f)", q.beat_alignment_significant, q.beat_alignment_shifted);
  add("beats with a keyframe %.2f", q.beat_hit_fraction);
  add("energy %.2f h/s (library %.2f)", q.figures.energy, lib.energy);
  add("loud / quiet third %.2f / %.2f h/s", q.energy_loud, q.energy_quiet);
  add("still %.2f (library %.2f)", q.figures.still_fraction, lib.still_fraction);
  add("repeats %.2f (library %.2f)", q.figures.repeat_fraction, lib.repeat_fraction);
  add("foot slide %.2f h/s (library %.2f)", q.figures.foot_slide, lib.foot_slide);
  add("PFC %.2f (library %.2f)", q.figures.pfc, lib.pfc);
  write_feature_plot(req.out.plot, plot);
}

}  // namespace

DanceResult run_dance(DanceRequest& req, compute::Backend& backend) {
  DanceResult res;
  nlohmann::json& timing = res.timing;
  timing["motion_analysis_s"] = req.seconds_motion;
  timing["graph_s"] = req.seconds_graph;
  Stopwatch watch;
  analyse_music_stage(req, res, backend);
  timing["music_analysis_s"] = watch.lap();
  throw_if_interrupted();
  synthesis_stage(req, res, backend);
  timing["synthesis_s"] = watch.lap();
  res.contacts = contacts_along(req.graph, res.choreo);
  beat_snap_stage(req, res);
  // The blends turn an ankle no sharper than the library's feet turn (footplant.h).
  res.library_figures = library_figures(req.graph.library);
  if (req.foot.ankle_accel_limit <= 0)
    req.foot.ankle_accel_limit = res.library_figures.ankle_accel_p999 * res.library_figures.body_height / (res.choreo.fps * res.choreo.fps);
  res.footplant = clean_footplants(res.frames, res.contacts, res.choreo.fps, req.foot);
  // Then as the library's first skeleton plays it (its own bone lengths, not each clip's median
  // ones, move the feet), cleaned again: the video, the figures and the BVH all show these poses.
  // The second pass also holds what the first pass's partial corrections (its blends, the
  // let-go between one and two foot-max-correction) brought within reach.
  if (!req.foot.no_foot_cleanup) {
    play_on_skeleton(req.graph.library.clips[0], res.frames);
    const FootplantReport second = clean_footplants(res.frames, res.contacts, res.choreo.fps, req.foot);
    res.footplant.max_correction_m = std::max(res.footplant.max_correction_m, second.max_correction_m);
    res.footplant.max_root_drop_m = std::max(res.footplant.max_root_drop_m, second.max_root_drop_m);
  }
  timing["poses_s"] = watch.lap();
  throw_if_interrupted();

  const double fps = res.choreo.fps;
  res.quality = evaluate_dance(res.frames, fps, res.music.beats, res.choreo.asc_intensity);
  if (!req.out.bvh.empty() || !req.out.gltf.empty()) {
    watch.restart();
    export_skeleton_stage(req, res);
    timing["bvh_s"] = watch.lap();
  }
  res.played_frames_slide = played_frames_foot_slide(req.graph.library, StridedView<int64_t>(res.choreo.items, &PlayItem::frame));
  if (!req.out.plot.empty()) plot_stage(req, res);
  throw_if_interrupted();
  if (!req.out.mp4.empty() || !req.out.frames_dir.empty()) {
    watch.restart();
    const double render_only = render_stage(req, res);
    timing["render_encode_s"] = watch.lap();
    timing["render_only_s"] = render_only;
  }
  // The report's per-frame arrays are made from their curves as the writer reaches each one, never
  // held as JSON values (160 B a frame); in res.report they are null.
  DeferredArrays per_frame;
  res.report = dance_report(req, res, res.quality, backend, &per_frame);
  if (req.report_timing) res.report["timing"] = timing;
  if (!req.out.report.empty()) write_report(req.out.report, res.report, per_frame);
  return res;
}

void check_outputs(const DanceOutputs& out) {
  // Refuse before any work when an output folder is missing.
  for (const std::string* o : {&out.mp4, &out.bvh, &out.gltf, &out.report, &out.plot}) {
    if (o->empty()) continue;
    const auto parent = std::filesystem::path(*o).parent_path();
    std::error_code ec;
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw output_error(*o + ": folder " + parent.string() + " does not exist");
    if (std::filesystem::is_directory(*o, ec)) throw output_error(*o + ": is a directory");
  }
  // Each output is written in the format its option names, so a name that says another is a
  // usage error (a video called x.avi would be an MP4 all the same).
  const std::pair<const std::string*, std::vector<std::string>> formats[] = {
      {&out.mp4, {".mp4"}}, {&out.bvh, {".bvh"}}, {&out.gltf, {".glb", ".gltf"}}, {&out.report, {".json"}}, {&out.plot, {".png", ".svg"}}};
  for (const auto& [o, exts] : formats) {
    if (o->empty()) continue;
    std::string ext = std::filesystem::path(*o).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (std::find(exts.begin(), exts.end(), ext) != exts.end()) continue;
    std::string names;
    for (const auto& e : exts) names += (names.empty() ? "" : " or ") + e;
    throw usage_error(*o + ": this output is written as " + names + "; give it that extension");
  }
}

MotionLibrary load_library(const std::vector<std::string>& inputs, const MotionParams& mp, bool quiet) {
  MotionLibrary lib;
  for (auto& f : find_bvh_files(inputs)) {
    throw_if_interrupted();
    MotionClip c = load_motion_clip(f, mp);
    if (!quiet) print_warnings(c.warnings);
    lib.clips.push_back(std::move(c));
  }
  lib.index();
  return lib;
}

void load_dance_inputs(DanceRequest& req, const std::string& song, const std::string& motion, const GraphParams& gp,
                       const MotionParams& mp, compute::Backend& backend) {
  req.song_name = song;
  req.song_path = song;
  req.audio_track_path = song;
  probe_audio(song);
  throw_if_interrupted();
  Stopwatch watch;
  std::filesystem::path name = motion;
  if (name.filename().empty()) name = name.parent_path();  // a folder given as DIR/
  req.library_name = name.filename().string();
  if (std::filesystem::path(motion).extension() == ".dgraph") {
    req.graph = load_motion_graph(motion);
    req.seconds_graph = watch.lap();
    return;
  }
  MotionLibrary lib = load_library({motion}, mp, req.quiet);
  req.seconds_motion = watch.lap();
  throw_if_interrupted();
  req.graph = build_motion_graph(std::move(lib), gp, mp, backend, {});
  req.seconds_graph = watch.lap();
}

}  // namespace dg
