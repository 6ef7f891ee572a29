// The whole pipeline behind `dance` and `demo` (and the end-to-end benchmark): music analysis,
// synthesis, poses, and the outputs (MP4, PNG frames, BVH, JSON report, feature plot), with the
// time per stage. The motion graph comes in built or loaded.
#pragma once
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/io/loudness.h"
#include "host/motion/figures.h"
#include "host/synth/beat_snap.h"
#include "host/synth/footplant.h"
#include "host/synth/frame_store.h"
#include "host/synth/quality.h"
#include "host/music/analysis.h"
#include "host/synth/pose_sequence.h"
#include "render/rasterizer.h"
#include "render/video.h"

namespace dg {

struct DanceOutputs {
  std::string mp4, frames_dir, bvh, gltf, report, plot;
};

struct DanceRequest {
  std::string song_name;
  std::string library_name;  // what the plot's title calls the motion library
  // The song for the analysis: analysed from its file in streaming passes when song_path is set
  // (nothing of it held), else from analysis_pcm (mono at music.sample_rate).
  std::string song_path;
  std::vector<float> analysis_pcm;
  // The file whose audio the video carries, decoded block by block as the frames are encoded.
  std::string audio_track_path;
  std::optional<Loudness> loudness; // measured on the source (else on analysis_pcm; song_path measures its own)
  std::vector<std::string> audio_warnings;
  MotionGraph graph;
  // The skeleton the BVH and glTF carry the dance on (--skeleton): the library's first clip's when
  // empty; another rig gets the dance scaled by the ratio of the body heights.
  std::optional<MotionClip> rig;
  MusicParams music;
  SynthParams synth;
  FootplantParams foot;
  RenderOptions render;
  VideoOptions video;
  DanceOutputs out;
  bool quiet = false;
  bool report_frames = true;       // --no-report-frames leaves the per-frame arrays out (about 160 bytes a frame)
  bool report_timing = true;       // --no-timing leaves it out: the report is then byte-reproducible
  double seconds_motion = 0, seconds_graph = 0;  // spent before (loading, building)
  nlohmann::json extra_report;      // merged into the report
};

struct DanceResult {
  MusicFeatures music;
  Choreography choreo;
  FrameStore frames;
  FootContacts contacts;  // along the frames
  BeatSnap snap;          // the time warp that put the chosen hand stops on the beats
  FootplantReport footplant;
  DanceQuality quality;
  MotionFigures library_figures;  // the library's own clips, measured as the dance is
  double played_frames_slide = 0;  // the library's own foot slide over the clip frames the dance plays, h/s
  nlohmann::json report;  // as written, but its per-frame arrays null (written from their curves)
  nlohmann::json timing;  // seconds per stage
};

DanceResult run_dance(DanceRequest& req, compute::Backend& backend);

// Refuses, before any work, outputs that cannot be written: a missing folder, a directory at the
// path (output errors), or a name whose extension is not its format's (a usage error).
void check_outputs(const DanceOutputs& out);

// The clips under the inputs (files and folders), each analysed; warnings on stderr unless quiet.
MotionLibrary load_library(const std::vector<std::string>& inputs, const MotionParams& mp, bool quiet = false);

// The song and the motion of a dance, into req: the song probed now (an unreadable one fails
// before the motion is loaded) and analysed and muxed from its file later; the motion a .dgraph
// loaded, or BVH files and folders analysed and built into a graph. Sets the names and timings.
void load_dance_inputs(DanceRequest& req, const std::string& song, const std::string& motion, const GraphParams& gp,
                       const MotionParams& mp, compute::Backend& backend);

}  // namespace dg
