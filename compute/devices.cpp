#include "compute/devices.h"

namespace dg::compute {

int auto_pick(const std::vector<DeviceInfo>& devices) {
  for (const auto& d : devices)
    if (d.hardware && d.has_compute_queue && d.type == "discrete GPU") return d.index;
  for (const auto& d : devices)
    if (d.hardware && d.has_compute_queue) return d.index;
  return -1;
}

}  // namespace dg::compute
