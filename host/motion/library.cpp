#include "host/motion/library.h"

#include <algorithm>

namespace dg {

void MotionLibrary::index() {
  offset.clear();
  int64_t o = 0;
  for (auto& c : clips) {
    offset.push_back(o);
    o += c.size();
  }
}

std::pair<int, int> MotionLibrary::locate(int64_t g) const {
  auto it = std::upper_bound(offset.begin(), offset.end(), g);
  const int c = static_cast<int>(it - offset.begin()) - 1;
  return {c, static_cast<int>(g - offset[c])};
}

std::vector<int> MotionLibrary::clip_of_frames() const {
  std::vector<int> clip_of(frames());
  for (size_t c = 0; c < clips.size(); ++c)
    for (size_t f = 0; f < clips[c].size(); ++f) clip_of[offset[c] + f] = static_cast<int>(c);
  return clip_of;
}

double MotionLibrary::floor_shift(int clip) const {
  auto floor = [&](int c) { return 0.5 * (clips[c].ankle_floor[0] + clips[c].ankle_floor[1]); };
  return clips.empty() ? 0.0 : floor(0) - floor(clip);
}

glm::dvec3 link_velocity(const MotionClip& c, int f, int l) {
  const int n = static_cast<int>(c.size());
  const int a = std::max(0, f - 1), b = std::min(n - 1, f + 1);
  if (a == b) return glm::dvec3(0.0);
  return (c.links[b][l] - c.links[a][l]) / double(b - a);
}

}  // namespace dg
