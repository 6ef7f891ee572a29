// dancegraph devices: every Vulkan device with the limits that matter, and the one auto picks.
#include <cstdio>

#include "compute/devices.h"
#include "host/cli/args.h"
#include "host/cli/subcommands.h"
#include "host/util/error.h"

namespace dg::cli {

namespace {
void print_device(const compute::DeviceInfo& d) {
  std::printf("device %d: %s\n", d.index, d.name.c_str());
  std::printf("  type                        %s\n", d.type.c_str());
  std::printf("  API version                 %s\n", d.api_version.c_str());
  std::printf("  subgroup size               %u\n", d.subgroup_size);
  std::printf("  maxStorageBufferRange       %llu bytes (%.0f MiB)\n", (unsigned long long)d.max_storage_buffer_range,
              d.max_storage_buffer_range / 1048576.0);
  std::printf("  max shared memory           %u bytes\n", d.max_shared_memory);
  std::printf("  max workgroup invocations   %u (size %u x %u x %u)\n", d.max_workgroup_invocations,
              d.max_workgroup_size[0], d.max_workgroup_size[1], d.max_workgroup_size[2]);
  std::printf("  max push constants          %u bytes\n", d.max_push_constants);
  std::printf("  timestamp period            %g ns\n", d.timestamp_period_ns);
  std::printf("  compute queue               %s\n", d.has_compute_queue ? "yes" : "no");
}
}  // namespace

int cmd_devices(const std::vector<std::string>& args) {
  ArgParser p("devices", "devices", "List every Vulkan device with the limits that matter, and the one auto picks.");
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  std::vector<compute::DeviceInfo> devices;
  try {
    devices = compute::list_devices();
  } catch (const Error& e) {
    std::printf("no Vulkan: %s\n--backend auto uses the CPU backend\n", e.what());
    return 0;
  }
  if (devices.empty()) std::printf("no Vulkan device found\n");
  for (auto& d : devices) print_device(d);
  const int pick = compute::auto_pick(devices);
  if (pick >= 0)
    std::printf("--backend auto picks: vulkan on device %d (%s)\n", pick, devices[pick].name.c_str());
  else
    std::printf("--backend auto picks: cpu (no hardware GPU; a software Vulkan device is slower than the CPU path)\n");
  return 0;
}

}  // namespace dg::cli
