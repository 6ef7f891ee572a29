// Pose descriptors (rows of D floats): the 17 link directions and sqrt(alpha) times their
// velocities (1/s), so that Eq. 9 between two frames is one dot product.
#pragma once
#include <vector>

#include "host/motion/library.h"

namespace dg {

constexpr int kDescriptorDim = kLinks * 6;
std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha);

}  // namespace dg
