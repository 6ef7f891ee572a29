#include "compute/devices.h"

#include "compute/vulkan/context.h"
#include "compute/vulkan/fp_state.h"

namespace dg::compute {

int validation_error_count() { return vk::validation_error_count(); }
bool validation_layer_available() { return vk::validation_layer_available(); }

std::vector<DeviceInfo> list_devices() {
  vk::FpStateGuard fp;
  vk::Instance instance(false);
  return instance.devices();
}

}  // namespace dg::compute
