// CPU-vs-Vulkan conformance: every kernel on random and real inputs, compared with a stated
// tolerance. Used by `dancegraph conformance` and by the ctest conformance tests.
#pragma once
#include <string>
#include <vector>

#include "compute/backend.h"

namespace dg::compute {

struct ConformanceRow {
  std::string kernel;
  std::string inputs;  // "random" or the real input's name
  int cases = 0;
  double max_error = 0;  // in the kernel's error metric (see tolerance_doc)
  double tolerance = 0;
  std::string tolerance_doc;
  bool pass() const { return max_error <= tolerance; }
};

struct ConformanceOptions {
  unsigned seed = 1;
  bool quick = false;    // fewer and smaller random cases (unit tests)
};

// A path-scoring batch that owns its arrays.
struct OwnedPathScoreInput {
  std::vector<float> stop, intensity, music_beat, music_intensity, reuse, energy, music_energy, skate;
  std::vector<int32_t> seg_offset, seg_length;
  int paths = 0, max_segments = 0, window = 0;
};

// A real input for the kernels, prepared by the caller (songs, clips and synthesis batches are
// the domain's business, not compute's).
struct RealInput {
  std::string name;
  std::vector<float> signal;  // mono analysis-rate audio (empty if none)
  int nfft = 2048, hop = 128;
  std::vector<float> descriptors;  // pose descriptors, row-major (empty if none)
  int64_t descriptor_rows = 0;
  int descriptor_dim = 0;
  std::vector<int32_t> clip_end;  // per descriptor row: one past the last frame of its clip
  OwnedPathScoreInput paths;  // a real batch of synthesis paths (paths = 0 if none)
  PathScoreInput paths_input() const {
    return {paths.stop, paths.intensity, paths.seg_offset, paths.seg_length, paths.paths,
            paths.max_segments, paths.window, paths.music_beat, paths.music_intensity, paths.reuse,
            paths.energy,  paths.music_energy, paths.skate};
  }
};

// Every kernel on `reference` (the CPU backend) and `candidate` (usually Vulkan) over random
// inputs and the given real ones. Similarity is also checked against a double-precision
// reference.
std::vector<ConformanceRow> run_conformance(Backend& reference, Backend& candidate, const ConformanceOptions& options,
                                            const std::vector<RealInput>& real_inputs);
std::string format_conformance(const std::vector<ConformanceRow>& rows);

}  // namespace dg::compute
