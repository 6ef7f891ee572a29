#include "compute/devices.h"

#include "compute/vulkan/context.h"
#include "compute/vulkan/fp_state.h"

namespace dg::compute {

std::vector<DeviceInfo> list_devices() {
  vk::FpStateGuard fp;
  vk::Instance instance(false);
  return instance.devices();
}

}  // namespace dg::compute
