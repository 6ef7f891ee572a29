#include "host/pipeline/demo.h"

#include "assets/demo_motion.h"

namespace dg {

MotionLibrary demo_library(const MotionParams& mp) {
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) {
    const std::string text = format_bvh(c.bvh);
    lib.clips.push_back(make_motion_clip(c.bvh, c.name + ".bvh", fnv1a(text.data(), text.size()), mp));
  }
  lib.index();
  return lib;
}

}  // namespace dg
