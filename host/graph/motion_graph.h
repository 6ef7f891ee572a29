// The motion graph (paper Sec. IV): frames of all clips are nodes; each frame leads to the next
// one of its clip, and candidate transitions join similar poses (Eq. 9) with a cubic transition
// motion (Eq. 10) whose duration keeps every link's angular velocity within the data's maximum.
// Pruned to the largest strongly connected component: no dead ends, no endless loops.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "compute/backend.h"
#include "host/motion/motion.h"
#include "host/util/params.h"

namespace dg {

struct GraphParams {
  double alpha = 0.02;        // s^2: weight of the link-velocity term of Eq. 9 (all links)
  double threshold = 16.0;    // Eq. 9 value a pair must reach (the pose term alone is at most 17)
  double min_gap = 1.0;       // s: pairs closer than this within one clip are not transitions
  int max_out = 6;            // transitions kept per source frame (the most similar)
  double max_transition = 1.5;  // s: longest transition considered
  double min_transition = 0.1;  // s
  double omega_percentile = 99.5;  // percentile of link angular speeds taken as "the maximum"
  int tile = 0;               // frames per similarity tile side; 0: the backend's (tile_side)
  void describe(ParamTable& t);
  // The tile side used on a backend: `tile` when set, else 768 on the CPU (as fast as 512 and
  // about 20% ahead of 1024, whose 4 MB tiles leave the cache before they are scanned) and 1024
  // on Vulkan (fewer, larger dispatches).
  int tile_side(bool vulkan) const { return tile > 0 ? tile : vulkan ? 1024 : 768; }
};

struct Transition {
  uint32_t from = 0, to = 0;  // global frame indices
  uint16_t duration = 0;      // frames of the cubic transition (T of Eq. 10)
  float similarity = 0;
};

struct GraphStats {
  int64_t frames = 0, candidates = 0, too_fast = 0, kept = 0, component_frames = 0, dropped_frames = 0,
          dropped_transitions = 0;
  double best_similarity = 0;  // the most similar eligible pair, whether or not above threshold
  double seconds_similarity = 0, seconds_transitions = 0, seconds_prune = 0, gflops = 0;
  std::string backend;
};

struct MotionLibrary {
  std::vector<MotionClip> clips;
  std::vector<int64_t> offset;  // global index of each clip's first frame
  int64_t frames() const { return offset.empty() ? 0 : offset.back() + clips.back().size(); }
  void index();  // fills offset
  std::pair<int, int> locate(int64_t global) const;  // (clip, frame)
};

struct MotionGraph {
  MotionLibrary library;
  GraphParams params;
  MotionParams motion_params;
  std::array<double, kLinks> omega_max{};  // rad/s
  std::vector<Transition> transitions;     // sorted by (from, to)
  std::vector<uint32_t> out_begin;         // CSR over transitions by source frame (frames + 1)
  std::vector<uint8_t> in_component;       // per frame
  GraphStats stats;
  // Next frame in the same clip, if it stays in the component; -1 otherwise.
  int64_t next_in_clip(int64_t f) const;
  std::pair<const Transition*, const Transition*> out(int64_t f) const {
    return {transitions.data() + out_begin[f], transitions.data() + out_begin[f + 1]};
  }
};

// Pose descriptors (rows of D floats): the 17 link directions and sqrt(alpha) times their
// velocities (1/s), so that Eq. 9 between two frames is one dot product.
constexpr int kDescriptorDim = kLinks * 6;
std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha);

using Progress = std::function<void(const char* stage, double fraction)>;

// A pair of frames whose Eq. 9 similarity reaches the threshold and is a local maximum of the
// similarity surface (8 neighbours, within the two clips).
struct Candidate {
  uint32_t from, to;
  float s;
  uint16_t duration = 0;
};
// The tiled similarity pass with fused extraction (both directions of each symmetric pair);
// never holds more than one tile per thread of the N x N matrix.
std::vector<Candidate> similarity_candidates(const MotionLibrary& lib, const GraphParams& params, double fps,
                                             compute::Backend& backend, const Progress& progress = {},
                                             double* flops = nullptr, double* best_similarity = nullptr);

// Throws dg::Error(Input) when no transition survives (saying which threshold would give some).
MotionGraph build_motion_graph(MotionLibrary library, const GraphParams& params, const MotionParams& motion_params,
                               compute::Backend& backend, const Progress& progress = {});

// Eq. 10 transition motion: link directions for f = 0..T (renormalised), from frame a to b.
std::vector<std::array<glm::dvec3, kLinks>> transition_links(const MotionLibrary& lib, int64_t a, int64_t b, int T);
// The smallest duration in [tmin, tmax] frames whose angular speeds stay within omega_max, or 0.
int transition_duration(const MotionLibrary& lib, int64_t a, int64_t b, const std::array<double, kLinks>& omega_max,
                        int tmin, int tmax);
// Link direction derivative at a frame of the library (per frame).
glm::dvec3 link_velocity(const MotionClip& c, int frame, int link);

// Versioned binary file: the parameters, the source clips (paths and content hashes), the
// transitions and a checksum. Loading re-reads the clips and refuses changed ones.
void save_motion_graph(const std::string& path, const MotionGraph& g);
MotionGraph load_motion_graph(const std::string& path);
// The file's contents without touching the source clips (the loader's first half; fuzzed).
struct GraphFileContents {
  GraphParams params;
  MotionParams motion_params;
  struct Clip {
    std::string path;
    uint64_t hash = 0, frames = 0;
  };
  std::vector<Clip> clips;
  std::vector<Transition> transitions;
};
GraphFileContents parse_motion_graph_file(const std::string& bytes, const std::string& name);
constexpr uint32_t kGraphFileVersion = 1;

}  // namespace dg
