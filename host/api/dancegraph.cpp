#include "host/api/dancegraph.h"

#include <new>

#include "host/pipeline/dance_pipeline.h"
#include "host/util/error.h"

namespace dancegraph {
namespace {

// Runs f, turning the project's errors into the API's (with the same exit codes and messages).
template <class F>
auto translated(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const dg::Error& e) {
    throw Error(e.exit_code(), e.what());
  } catch (const std::bad_alloc&) {
    throw Error(static_cast<int>(dg::ErrorKind::Internal), "out of memory");
  }
}

std::unique_ptr<dg::compute::Backend> backend_named(const std::string& name, bool quiet) {
  dg::compute::BackendOptions o;
  o.choice = dg::compute::parse_backend_choice(name);
  o.quiet = quiet;
  return dg::compute::make_backend(o);
}

}  // namespace

DanceSummary dance(const std::string& song, const std::string& motion, const DanceOptions& options) {
  return translated([&] {
    dg::DanceRequest req;
    req.out.mp4 = options.video;
    req.out.bvh = options.bvh;
    req.out.gltf = options.gltf;
    req.out.report = options.report;
    req.out.plot = options.plot;
    req.quiet = options.quiet;
    if (options.width < 16 || options.height < 16 || options.width > 7680 || options.height > 4320 ||
        options.width % 2 || options.height % 2)
      throw dg::usage_error("video size " + std::to_string(options.width) + "x" + std::to_string(options.height) +
                            ": width and height must be even, from 16x16 to 7680x4320");
    req.render.width = options.width;
    req.render.height = options.height;
    req.synth.seed = options.seed;
    dg::check_outputs(req.out);
    auto backend = backend_named(options.backend, options.quiet);
    dg::load_dance_inputs(req, song, motion, dg::GraphParams{}, dg::MotionParams{}, *backend);
    const dg::DanceResult r = dg::run_dance(req, *backend);
    DanceSummary s;
    s.duration_s = r.music.duration;
    s.tempo_bpm = r.music.tempo_bpm;
    s.fps = r.choreo.fps;
    s.meter = r.music.meter;
    s.frames = static_cast<int64_t>(r.frames.size());
    s.beats_s = r.music.beats;
    s.downbeats_s = r.music.downbeats;
    s.energy = r.quality.figures.energy;
    s.still_fraction = r.quality.figures.still_fraction;
    s.repeat_fraction = r.quality.figures.repeat_fraction;
    s.beat_alignment = r.quality.beat_alignment_significant;
    s.foot_slide = r.quality.figures.foot_slide;
    return s;
  });
}

BeatAnalysis analyze_beats(const std::string& song, const std::string& backend) {
  return translated([&] {
    auto b = backend_named(backend, true);
    const dg::MusicFeatures m = dg::analyze_music_file(song, dg::MusicParams{}, *b);
    BeatAnalysis a;
    a.duration_s = m.duration;
    a.tempo_bpm = m.tempo_bpm;
    a.meter = m.meter;
    a.subdivision = m.subdivision;
    a.beats_s = m.beats;
    a.downbeats_s = m.downbeats;
    return a;
  });
}

const char* version() { return DG_VERSION; }

}  // namespace dancegraph
