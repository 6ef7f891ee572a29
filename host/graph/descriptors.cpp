#include "host/graph/descriptors.h"

#include <cmath>

namespace dg {

std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha) {
  const int64_t n = lib.frames();
  std::vector<float> d(n * kDescriptorDim);
  const double w = std::sqrt(alpha);
  for (size_t ci = 0; ci < lib.clips.size(); ++ci) {
    const MotionClip& c = lib.clips[ci];
    for (size_t f = 0; f < c.size(); ++f) {
      float* row = d.data() + (lib.offset[ci] + f) * kDescriptorDim;
      for (int l = 0; l < kLinks; ++l) {
        const glm::dvec3 v = c.links[f][l];
        const glm::dvec3 vel = link_velocity(c, static_cast<int>(f), l) * c.fps * w;  // per second
        for (int k = 0; k < 3; ++k) {
          row[l * 3 + k] = static_cast<float>(v[k]);
          row[kLinks * 3 + l * 3 + k] = static_cast<float>(vel[k]);
        }
      }
    }
  }
  return d;
}

}  // namespace dg
