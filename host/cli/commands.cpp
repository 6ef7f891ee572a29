#include "host/cli/commands.h"

#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>

#include "compute/backend.h"
#include "compute/error.h"
#include "compute/vulkan/context.h"
#include "host/cli/args.h"
#include "host/cli/command_common.h"
#include "host/cli/conformance.h"

namespace dg::cli {


void add_backend_options(ArgParser& p) {
  p.option("backend", "auto|cpu|vulkan", "compute backend; auto picks Vulkan only on a hardware GPU", "auto");
  p.option("device", "N", "Vulkan device index (see dancegraph devices)", "-1");
}

compute::BackendOptions backend_options(const ArgParser& p) {
  compute::BackendOptions o;
  o.choice = compute::parse_backend_choice(p.get("backend"));
  o.device = p.get_int("device", -1, 64);
  return o;
}

std::string default_data_dir() {
  if (const char* env = std::getenv("DANCEGRAPH_DATA")) return env;
  for (const char* c : {"../shared/data", "../../shared/data", "../../../shared/data"})
    if (std::filesystem::exists(std::string(c) + "/README.md")) return c;
  return {};
}

namespace {

int cmd_devices(const std::vector<std::string>& args) {
  ArgParser p("devices", "devices", "List every Vulkan device with the limits that matter, and the one auto picks.");
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  std::vector<vk::DeviceInfo> devices;
  try {
    vk::Instance instance(false);
    devices = instance.devices();
  } catch (const Error& e) {
    std::printf("no Vulkan: %s\n--backend auto uses the CPU backend\n", e.what());
    return 0;
  }
  if (devices.empty()) std::printf("no Vulkan device found\n");
  for (auto& d : devices) {
    std::printf("device %d: %s\n", d.index, d.name.c_str());
    std::printf("  type                        %s\n", d.type.c_str());
    std::printf("  API version                 %s\n", vk::api_version_string(d.api_version).c_str());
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
  const int pick = vk::Instance::auto_pick(devices);
  if (pick >= 0)
    std::printf("--backend auto picks: vulkan on device %d (%s)\n", pick, devices[pick].name.c_str());
  else
    std::printf("--backend auto picks: cpu (no hardware GPU; a software Vulkan device is slower than the CPU path)\n");
  return 0;
}

int cmd_conformance(const std::vector<std::string>& args) {
  ArgParser p("conformance", "conformance [--device N] [--seed S] [--quick] [--data DIR]",
              "Run every kernel on the CPU backend and on a Vulkan device over random and real inputs; print a table.\n"
              "Exits 1 when any kernel exceeds its tolerance.");
  p.option("device", "N", "Vulkan device index (default: the best hardware GPU, else device 0)", "-1");
  p.option("seed", "S", "random seed", "1");
  p.option("data", "DIR", "shared data folder with real songs and clips (default: ../shared/data if present)");
  p.flag("quick", "fewer, smaller cases");
  p.flag("validation", "enable the Khronos validation layer when installed");
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  compute::BackendOptions o;
  o.choice = compute::BackendChoice::Vulkan;
  o.device = p.get_int("device", -1, 64);
  o.validation = p.has("validation");
  auto cpu = compute::make_cpu_backend();
  auto vkb = compute::make_vulkan_backend(o);
  ConformanceOptions co;
  co.seed = static_cast<unsigned>(p.get_int("seed", 0, 1 << 30));
  co.quick = p.has("quick");
  co.data_dir = p.maybe("data").value_or(default_data_dir());
  std::printf("cpu vs vulkan on %s\n", vkb->device_name().c_str());
  auto rows = run_conformance(*cpu, *vkb, co);
  std::fputs(format_conformance(rows).c_str(), stdout);
  int failed = 0;
  for (auto& r : rows) failed += !r.pass();
  std::printf("%zu passed, %d failed\n", rows.size() - failed, failed);
  return failed ? 1 : 0;
}

const std::map<std::string, std::function<int(const std::vector<std::string>&)>>& commands() {
  static const std::map<std::string, std::function<int(const std::vector<std::string>&)>> table = {
      {"devices", cmd_devices},
      {"conformance", cmd_conformance},
      {"beats", cmd_beats},
      {"motion", cmd_motion},
      {"graph", cmd_graph},
      {"dance", cmd_dance},
      {"demo", cmd_demo},
  };
  return table;
}

}  // namespace

bool is_command(const std::string& name) { return commands().count(name) > 0; }

int run_command(const std::string& name, const std::vector<std::string>& args) {
  auto it = commands().find(name);
  if (it == commands().end()) throw usage_error("unknown command '" + name + "'");
  return it->second(args);
}

}  // namespace dg::cli
