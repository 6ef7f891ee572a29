#include "host/cli/dance_pipeline.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/music/music_json.h"
#include "host/synth/bvh_export.h"
#include "host/synth/quality.h"
#include "host/util/atomic_file.h"
#include "host/util/interrupt.h"
#include "render/plot.h"
#include "render/render_video.h"

namespace dg::cli {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

nlohmann::json segments_json(const MotionGraph& g, const Choreography& ch) {
  nlohmann::json segs = nlohmann::json::array();
  size_t i = 0;
  while (i < ch.items.size()) {
    const PlayItem& it = ch.items[i];
    if (it.frame >= 0) {
      auto [c, f] = g.library.locate(it.frame);
      size_t j = i + 1;
      while (j < ch.items.size() && ch.items[j].frame == ch.items[j - 1].frame + 1 &&
             g.library.locate(ch.items[j].frame).first == c)
        ++j;
      segs.push_back({{"type", "clip"}, {"clip", g.library.clips[c].name}, {"first_frame", f},
                      {"last_frame", f + static_cast<int>(j - i) - 1}, {"out_first", i}, {"out_frames", j - i}});
      i = j;
    } else {
      const Transition& t = g.transitions[it.transition];
      auto [ca, fa] = g.library.locate(t.from);
      auto [cb, fb] = g.library.locate(t.to);
      size_t j = i + 1;
      while (j < ch.items.size() && ch.items[j].transition == it.transition && ch.items[j].step == ch.items[j - 1].step + 1) ++j;
      segs.push_back({{"type", "transition"}, {"from_clip", g.library.clips[ca].name}, {"from_frame", fa},
                      {"to_clip", g.library.clips[cb].name}, {"to_frame", fb}, {"duration_frames", t.duration},
                      {"similarity", t.similarity}, {"out_first", i}, {"out_frames", j - i}});
      i = j;
    }
  }
  return segs;
}

}  // namespace

DanceResult run_dance(DanceRequest& req, compute::Backend& backend) {
  DanceResult res;
  nlohmann::json timing;
  timing["motion_analysis_s"] = req.seconds_motion;
  timing["graph_s"] = req.seconds_graph;
  auto t = Clock::now();
  res.music = analyze_music(req.analysis_pcm, req.music, backend, req.song_name);
  res.music.warnings.insert(res.music.warnings.begin(), req.audio_warnings.begin(), req.audio_warnings.end());
  timing["music_analysis_s"] = since(t);
  if (!req.quiet)
    for (auto& w : res.music.warnings) std::fprintf(stderr, "dancegraph: warning: %s\n", w.c_str());
  throw_if_interrupted();

  t = Clock::now();
  res.choreo = synthesize(req.graph, res.music, req.synth, backend);
  timing["synthesis_s"] = since(t);
  if (!req.quiet) {
    for (auto& w : res.choreo.warnings) std::fprintf(stderr, "dancegraph: warning: %s\n", w.c_str());
    if (res.choreo.any_truncated)
      std::fprintf(stderr, "dancegraph: note: the path bound (--max-paths %d) sampled paths in some steps (see the report)\n",
                   req.synth.max_paths);
  }
  t = Clock::now();
  res.frames = pose_sequence(req.graph, res.choreo);
  timing["poses_s"] = since(t);
  throw_if_interrupted();

  const double fps = res.choreo.fps;
  if (!req.out.bvh.empty()) {
    t = Clock::now();
    write_bvh(req.out.bvh, retarget_to_bvh(req.graph.library.clips[0], res.frames, fps));
    timing["bvh_s"] = since(t);
  }
  DanceQuality q = evaluate_dance(res.frames, fps, res.music.beats, res.choreo.asc_intensity);

  // Report.
  nlohmann::json& r = res.report;
  r["song"] = req.song_name;
  r["duration_s"] = res.music.duration;
  r["fps"] = fps;
  r["frames"] = res.frames.size();
  r["backend"] = backend.name();
  r["device"] = backend.device_name();
  r["music"] = music_to_json(res.music, fps);
  r["segments"] = segments_json(req.graph, res.choreo);
  r["features"] = {{"mc_stop", res.choreo.mc_stop},
                   {"asc_beat", res.choreo.asc_beat},
                   {"mc_intensity", res.choreo.mc_intensity},
                   {"asc_intensity", res.choreo.asc_intensity},
                   {"mc_intensity_z", res.choreo.mc_intensity_z},
                   {"asc_intensity_z", res.choreo.asc_intensity_z}};
  nlohmann::json steps = nlohmann::json::array();
  for (auto& s : res.choreo.steps)
    steps.push_back({{"out_frame", s.out_frame}, {"paths", s.paths}, {"bound_cut_paths", s.truncated},
                     {"best_beat_score", s.best_beat}, {"chosen_beat_score", s.chosen_beat},
                     {"chosen_intensity_score", s.chosen_intensity}, {"committed_frames", s.committed}});
  r["steps"] = steps;
  r["path_bound_cut_paths"] = res.choreo.any_truncated;
  r["quality"] = {{"beat_hit_fraction_50ms", q.beat_hit_fraction},
                  {"beat_alignment_score", q.beat_alignment},
                  {"intensity_correlation", q.intensity_correlation}};
  r["graph"] = {{"clips", req.graph.library.clips.size()}, {"frames", req.graph.stats.frames},
                {"transitions", req.graph.transitions.size()}, {"component_frames", req.graph.stats.component_frames}};
  {
    ParamTable a("synthesis"), b("music");
    SynthParams sp = req.synth;
    MusicParams mp = req.music;
    sp.describe(a);
    mp.describe(b);
    r["parameters"] = {{"synthesis", a.to_json()}, {"music", b.to_json()}, {"rhythm_only", req.synth.rhythm_only},
                       {"random_walk", req.synth.random_walk}};
  }
  r["warnings"] = res.choreo.warnings;
  for (auto& [k, v] : req.extra_report.items()) r[k] = v;

  if (!req.out.plot.empty())
    write_feature_plot(req.out.plot, fps, res.choreo.asc_beat, res.choreo.mc_stop, res.choreo.asc_intensity_z,
                       res.choreo.mc_intensity_z);

  if (!req.out.mp4.empty() || !req.out.frames_dir.empty()) {
    RenderJob job;
    job.mp4 = req.out.mp4;
    job.frames_dir = req.out.frames_dir;
    job.render = req.render;
    job.render.fps = fps;
    job.video = req.video;
    job.video.width = req.render.width;
    job.video.height = req.render.height;
    job.video.fps = fps;
    job.audio = &req.song_audio;
    const bool tty = ::isatty(2);
    auto start = Clock::now();
    auto last = std::make_shared<Clock::time_point>(Clock::now());
    if (!req.quiet)
      job.progress = [tty, start, last](int64_t done, int64_t total) {
        const double el = since(start);
        const double eta = done ? el * (total - done) / done : 0;
        if (tty) {
          if (done % 5 && done != total) return;
          const int bar = static_cast<int>(30.0 * done / total);
          std::fprintf(stderr, "\rrender+encode [%.*s%*s] %5.1f%%  %lld/%lld frames  ETA %.0f s ", bar,
                       "##############################", 30 - bar, "", 100.0 * done / total, (long long)done,
                       (long long)total, eta);
          if (done == total) std::fprintf(stderr, "\n");
        } else if (since(*last) > 5 || done == total) {
          *last = Clock::now();
          std::fprintf(stderr, "render+encode: %lld/%lld frames, ETA %.0f s\n", (long long)done, (long long)total, eta);
        }
      };
    t = Clock::now();
    RenderStats rs = render_dance(joint_positions(res.frames), job);
    timing["render_encode_s"] = since(t);
    timing["render_only_s"] = rs.render_seconds;
  }
  if (req.report_timing) r["timing"] = timing;
  res.timing = timing;
  if (!req.out.report.empty()) write_file_atomic(req.out.report, r.dump(1) + "\n");
  return res;
}

}  // namespace dg::cli
