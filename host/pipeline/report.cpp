#include "host/pipeline/report.h"

#include <cstdio>
#include <ostream>
#include <streambuf>

#include "host/util/atomic_file.h"
#include "host/util/error.h"
#include "host/util/json_stream.h"

#include "host/music/music_json.h"
#include "host/util/params.h"

namespace dg {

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

namespace {

nlohmann::json steps_json(const Choreography& ch) {
  nlohmann::json steps = nlohmann::json::array();
  for (auto& s : ch.steps)
    steps.push_back({{"out_frame", s.out_frame}, {"paths", s.paths}, {"bound_cut_paths", s.truncated},
                     {"best_beat_score", s.best_beat}, {"chosen_beat_score", s.chosen_beat},
                     {"chosen_intensity_score", s.chosen_intensity}, {"committed_frames", s.committed},
                     {"every_path_replays", s.every_path_replays}});
  return steps;
}

nlohmann::json parameters_json(const DanceRequest& req) {
  SynthParams sp = req.synth;
  MusicParams mp = req.music;
  FootplantParams fp = req.foot;
  return {{"synthesis", bind_params("synthesis", sp).to_json()},
          {"foot_cleanup", bind_params("foot cleanup", fp).to_json()},
          {"music", bind_params("music", mp).to_json()},
          {"rhythm_only", req.synth.rhythm_only},
          {"random_walk", req.synth.random_walk}};
}

}  // namespace

nlohmann::json dance_report(const DanceRequest& req, const DanceResult& res, const DanceQuality& q,
                            const compute::Backend& backend, DeferredArrays* deferred) {
  const Choreography& ch = res.choreo;
  nlohmann::json r;
  r["song"] = req.song_name;
  r["duration_s"] = res.music.duration;
  r["fps"] = ch.fps;
  r["frames"] = res.frames.size();
  r["backend"] = backend.name();
  r["device"] = backend.device_name();
  r["music"] = music_to_json(res.music, ch.fps, req.report_frames, deferred, "/music");
  r["segments"] = segments_json(req.graph, ch);
  const std::pair<const char*, const FrameCurve*> features[] = {
      {"mc_stop", &ch.mc_stop},         {"asc_beat", &ch.asc_beat},
      {"mc_intensity", &ch.mc_intensity}, {"asc_intensity", &ch.asc_intensity},
      {"mc_intensity_scaled", &ch.mc_intensity_scaled}, {"energy_target", &ch.energy_target}};
  if (req.report_frames) {
    for (const auto& [name, curve] : features) place_array(r, std::string("/features/") + name, numbers_of(*curve), deferred);
    place_array(r, "/features/energy_h_per_s", numbers_of(q.figures.speed), deferred);
  } else
    r["features"] = {{"left_out", "--no-report-frames"}};
  r["steps"] = steps_json(ch);
  r["path_bound_cut_paths"] = ch.any_truncated;
  r["mood"] = ch.mood;
  r["quality"] = {{"beat_hit_fraction_50ms", q.beat_hit_fraction},
                  {"beat_alignment_score", q.beat_alignment},
                  {"intensity_correlation", q.intensity_correlation},
                  {"energy_h_per_s", q.figures.energy},
                  {"still_fraction", q.figures.still_fraction},
                  {"repeat_fraction", q.figures.repeat_fraction},
                  {"beat_alignment_significant", q.beat_alignment_significant},
                  {"beat_alignment_significant_shifted", q.beat_alignment_shifted},
                  {"energy_loud_third_h_per_s", q.energy_loud},
                  {"energy_quiet_third_h_per_s", q.energy_quiet},
                  {"body_height_m", q.figures.body_height},
                  {"kinematic_beats_significant_s", q.figures.kinematic_beats_s},
                  {"foot_slide_h_per_s", q.figures.foot_slide},
                  {"root_speed_p999_h_per_s", q.figures.root_speed_p999},
                  {"ankle_accel_p999_h_per_s2", q.figures.ankle_accel_p999},
                  {"foot_sink_h", q.figures.foot_sink},
                  {"pfc", q.figures.pfc},
                  {"contacts_locked", res.footplant.contacts},
                  {"largest_foot_correction_cm", 100 * res.footplant.max_correction_m},
                  {"largest_root_drop_cm", 100 * res.footplant.max_root_drop_m},
                  {"keyframes_played", res.snap.keyframes},
                  {"keyframes_snapped_to_beats", res.snap.snapped},
                  {"largest_speed_change", res.snap.max_rate},
                  {"library", {{"body_height_m", res.library_figures.body_height},
                               {"energy_h_per_s", res.library_figures.energy},
                               {"still_fraction", res.library_figures.still_fraction},
                               {"repeat_fraction", res.library_figures.repeat_fraction},
                               {"foot_slide_h_per_s", res.library_figures.foot_slide},
                               {"played_frames_foot_slide_h_per_s", res.played_frames_slide},
                               {"root_speed_p999_h_per_s", res.library_figures.root_speed_p999},
                               {"ankle_accel_p999_h_per_s2", res.library_figures.ankle_accel_p999},
                               {"foot_sink_h", res.library_figures.foot_sink},
                               {"pfc", res.library_figures.pfc}}}};
  r["graph"] = {{"clips", req.graph.library.clips.size()}, {"frames", req.graph.stats.frames},
                {"transitions", req.graph.transitions.size()}, {"component_frames", req.graph.stats.component_frames}};
  r["parameters"] = parameters_json(req);
  r["warnings"] = ch.warnings;
  for (auto& [k, v] : req.extra_report.items()) r[k] = v;
  return r;
}

namespace {

// An output stream buffer over a stdio file, 64 kB at a time.
class FileStreamBuf : public std::streambuf {
 public:
  explicit FileStreamBuf(FILE* file) : file_(file) { setp(buf_, buf_ + sizeof buf_); }

 protected:
  int_type overflow(int_type c) override {
    if (sync() != 0) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) *pptr() = traits_type::to_char_type(c), pbump(1);
    return traits_type::not_eof(c);
  }
  int sync() override {
    const size_t n = static_cast<size_t>(pptr() - pbase());
    if (n > 0 && std::fwrite(pbase(), 1, n, file_) != n) return -1;
    setp(buf_, buf_ + sizeof buf_);
    return 0;
  }

 private:
  FILE* file_;
  char buf_[1 << 16];
};

}  // namespace

void write_report(const std::string& path, const nlohmann::json& report, const DeferredArrays& deferred) {
  AtomicFile file(path);
  FileStreamBuf buf(file.stream());
  std::ostream out(&buf);
  write_json(out, report, 1, deferred);  // report.dump(1)'s text
  out << '\n';
  out.flush();
  if (!out) throw output_error(path + ": write failed (disk full?)");
  file.commit();
}

}  // namespace dg
