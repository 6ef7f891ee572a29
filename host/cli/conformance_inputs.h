// Real inputs for the conformance run: the demo song and library (always available), and the
// songs and clips of the shared data folder when it is present.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "compute/kernels.h"

namespace dg {

struct OwnedPathScoreInput {
  std::vector<float> stop, intensity, music_beat, music_intensity;
  std::vector<int32_t> seg_offset, seg_length;
  int paths = 0, max_segments = 0, window = 0;
};

struct RealInput {
  std::string name;
  std::vector<float> signal;  // mono analysis-rate audio (empty if none)
  int nfft = 2048, hop = 128;
  std::vector<float> descriptors;  // pose descriptors, row-major (empty if none)
  int64_t descriptor_rows = 0;
  int descriptor_dim = 0;
  OwnedPathScoreInput paths;  // a real batch of synthesis paths (paths = 0 if none)
  compute::PathScoreInput paths_input() const {
    return {paths.stop, paths.intensity, paths.seg_offset, paths.seg_length, paths.paths,
            paths.max_segments, paths.window, paths.music_beat, paths.music_intensity};
  }
};

std::vector<RealInput> conformance_real_inputs(const std::string& data_dir, bool quick);

}  // namespace dg
