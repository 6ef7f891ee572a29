// The embedded demo's motion library: the project's own clips (assets/), analysed like files.
#pragma once
#include "host/motion/library.h"

namespace dg {

MotionLibrary demo_library(const MotionParams& mp);

}  // namespace dg
