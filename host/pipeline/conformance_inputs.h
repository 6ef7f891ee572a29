// Real inputs for the conformance run: the demo song and library (always available), and the
// songs and clips of the shared data folder when it is present.
#pragma once
#include <string>
#include <vector>

#include "compute/conformance.h"

namespace dg {

std::vector<compute::RealInput> conformance_real_inputs(const std::string& data_dir, bool quick);

}  // namespace dg
