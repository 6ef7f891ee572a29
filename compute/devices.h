// The compute devices this machine offers, without exposing a Vulkan type: what `dancegraph
// devices` prints and what `--backend auto` chooses from.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace dg::compute {

struct DeviceInfo {
  int index = 0;
  std::string name;
  std::string type;  // "discrete GPU", "integrated GPU", "virtual GPU", "CPU", "other"
  bool hardware = false;  // discrete or integrated GPU
  std::string api_version;
  uint32_t subgroup_size = 0;
  uint64_t max_storage_buffer_range = 0;
  uint32_t max_shared_memory = 0;
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_workgroup_size[3] = {0, 0, 0};
  uint32_t max_push_constants = 0;
  float timestamp_period_ns = 0;
  bool has_compute_queue = false;
};

// Every Vulkan device; throws dg::Error(Device) when there is no Vulkan driver.
std::vector<DeviceInfo> list_devices();
// Errors reported by VK_LAYER_KHRONOS_validation since start (0 when the layer is off), and
// whether the layer can be enabled here: for the conformance tests.
int validation_error_count();
bool validation_layer_available();
// Index of the first discrete GPU with a compute queue, else the first hardware GPU, else -1.
int auto_pick(const std::vector<DeviceInfo>& devices);

}  // namespace dg::compute
