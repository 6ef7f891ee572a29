// The motion-graph file (.dgraph): versioned binary with the parameters, the source clips (paths
// and content hashes), the transitions and a checksum. Loading re-reads the clips and refuses
// changed ones.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "host/graph/motion_graph.h"

namespace dg {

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
