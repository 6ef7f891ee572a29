// dancegraph's public C++ API (installed as <dancegraph/dancegraph.h>, linked as
// dancegraph::dancegraph): a song and a motion library in, a dance out as a video, BVH, glTF, a
// JSON report and a feature plot; and the song's beats alone. Only standard types cross it: no
// Vulkan, FFmpeg or OpenImageIO. Everything is deterministic for the same inputs and seed.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace dancegraph {

// What went wrong, with the command line's exit code for it: 1 a bad input file (the message
// names it), 2 a bad option, 3 no usable device, 4 an output that cannot be written, 130
// interrupted, 70 a bug. An output that fails is never left half-written at its path.
class Error : public std::runtime_error {
 public:
  Error(int exit_code, const std::string& message) : std::runtime_error(message), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

struct DanceOptions {
  // Outputs; each is written only when named, and must carry its format's extension.
  std::string video;   // .mp4: H.264 and the song's audio
  std::string bvh;     // .bvh: on the library's first skeleton
  std::string gltf;    // .glb, or .gltf with its .bin beside it
  std::string report;  // .json
  std::string plot;    // .png or .svg
  int width = 1280, height = 720;  // of the video
  int seed = 1;
  std::string backend = "auto";    // "auto", "cpu" or "vulkan"
  bool quiet = true;               // no progress or warnings on stderr
};

struct DanceSummary {
  double duration_s = 0, tempo_bpm = 0, fps = 0;
  int meter = 0;
  int64_t frames = 0;
  std::vector<double> beats_s, downbeats_s;
  // Measured from the dance's joint positions (body heights h per second).
  double energy = 0, still_fraction = 0, repeat_fraction = 0;
  double beat_alignment = 0;  // against the significant kinematic beats
  double foot_slide = 0;
};

// `song`: any audio file FFmpeg decodes. `motion`: a folder of BVH clips, a BVH file, or a graph
// built by `dancegraph graph` (.dgraph). Throws dancegraph::Error.
DanceSummary dance(const std::string& song, const std::string& motion, const DanceOptions& options = {});

struct BeatAnalysis {
  double duration_s = 0, tempo_bpm = 0;
  int meter = 0, subdivision = 0;
  std::vector<double> beats_s, downbeats_s;
};
BeatAnalysis analyze_beats(const std::string& song, const std::string& backend = "auto");

const char* version();

}  // namespace dancegraph
