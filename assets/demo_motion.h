// The embedded demo motion library: primitive dance motions (arm waves, steps, sways, turns,
// punches) on a simple 19-joint skeleton, in slow and fast variants, each made of key poses joined
// by minimum-jerk trajectories (Flash and Hogan 1985), so the hands stop at every key pose.
#pragma once
#include <string>
#include <vector>

#include "host/io/bvh.h"

namespace dg::assets {

struct DemoClip {
  std::string name;
  BvhClip bvh;
  std::vector<double> key_times;  // s: the key poses (where the hands stop)
};

std::vector<DemoClip> make_demo_motion_library();

}  // namespace dg::assets
