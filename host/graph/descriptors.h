// Pose descriptors (rows of D floats): the 17 link directions and sqrt(alpha) times their
// velocities (1/s), so that Eq. 9 between two frames is one dot product.
#pragma once
#include <cstdint>
#include <vector>

#include "host/motion/library.h"

namespace dg {

constexpr int kDescriptorDim = kLinks * 6;
std::vector<float> pose_descriptors(const MotionLibrary& lib, double alpha);
// The rows of global frames [begin, end) into out (end - begin rows): the same floats as those rows
// of pose_descriptors, so that a pass can compute the blocks it needs instead of holding them all.
void pose_descriptor_rows(const MotionLibrary& lib, double alpha, int64_t begin, int64_t end, float* out);

}  // namespace dg
