// libFuzzer target: the BVH reader on arbitrary bytes. Any dg::Error is a correct rejection;
// a crash, a sanitizer report or another exception is a finding.
#include <cstdint>
#include <string>

#include "host/util/error.h"
#include "host/io/bvh.h"
#include "host/motion/motion.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    dg::BvhClip c = dg::parse_bvh(text, "fuzz.bvh");
    // Past parsing: forward kinematics, the writer, and the body-model mapping.
    std::vector<glm::dmat4> w;
    dg::forward_kinematics(c, c.frames - 1, w);
    (void)dg::format_bvh(c);
    if (c.frames >= 2) (void)dg::make_motion_clip(c, "fuzz", 0, dg::MotionParams{});
  } catch (const dg::Error&) {
  }
  return 0;
}
