#include <cstdio>

#include "compute/backend.h"
#include "compute/devices.h"
#include "host/util/error.h"

namespace dg::compute {

BackendChoice parse_backend_choice(const std::string& s) {
  if (s == "auto") return BackendChoice::Auto;
  if (s == "cpu") return BackendChoice::Cpu;
  if (s == "vulkan") return BackendChoice::Vulkan;
  throw usage_error("--backend: '" + s + "' is not one of auto, cpu, vulkan");
}

std::unique_ptr<Backend> make_backend(const BackendOptions& options) {
  switch (options.choice) {
    case BackendChoice::Cpu:
      return make_cpu_backend();
    case BackendChoice::Vulkan:
      return make_vulkan_backend(options);
    case BackendChoice::Auto:
      break;
  }
  // auto: Vulkan only on a hardware GPU; a software device (lavapipe) is far slower than the CPU path.
  std::string why;
  try {
    const auto devices = list_devices();
    const int pick = options.device >= 0 ? options.device : auto_pick(devices);
    if (pick >= 0 && pick < static_cast<int>(devices.size()) && devices[pick].hardware) {
      BackendOptions o = options;
      o.device = pick;
      return make_vulkan_backend(o);
    }
    why = devices.empty() ? "no Vulkan device" : "no hardware GPU (only " + devices[0].name + ")";
  } catch (const Error& e) {
    why = e.what();
  }
  if (!options.quiet) std::fprintf(stderr, "dancegraph: backend auto: using the CPU: %s\n", why.c_str());
  return make_cpu_backend();
}

}  // namespace dg::compute
