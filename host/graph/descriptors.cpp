#include "host/graph/descriptors.h"

#include <algorithm>
#include <cmath>

namespace dg {

void pose_descriptor_rows(const MotionLibrary& lib, double alpha, int64_t begin, int64_t end, float* out) {
  if (begin >= end) return;
  const double w = std::sqrt(alpha);
  auto [ci, f0] = lib.locate(begin);
  for (int64_t g = begin; g < end; ++ci, f0 = 0) {
    const MotionClip& c = lib.clips[static_cast<size_t>(ci)];
    const int64_t last = std::min<int64_t>(static_cast<int64_t>(c.size()), f0 + (end - g));
    for (int64_t f = f0; f < last; ++f, ++g) {
      float* row = out + (g - begin) * kDescriptorDim;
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
}

std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha) {
  const int64_t n = lib.frames();
  std::vector<float> d(n * kDescriptorDim);
  pose_descriptor_rows(lib, alpha, 0, n, d.data());
  return d;
}

}  // namespace dg
