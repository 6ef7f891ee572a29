// dancegraph conformance: every kernel on the CPU and on a Vulkan device, compared.
#include <cstdio>

#include "compute/conformance.h"
#include "host/cli/args.h"
#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/pipeline/conformance_inputs.h"
#include "host/util/interrupt.h"

namespace dg::cli {

namespace {
struct ConformanceParams {
  int device = -1;
  int seed = 1;
  bool quick = false;
  bool validation = false;
  static const std::vector<ParamDecl<ConformanceParams>>& params();
};

const std::vector<ParamDecl<ConformanceParams>>& ConformanceParams::params() {
  static const std::vector<ParamDecl<ConformanceParams>> table = {
      {"device", "", -1, 64, &ConformanceParams::device, "Vulkan device index (-1: the best hardware GPU, else device 0)"},
      {"seed", "", 0, 1 << 30, &ConformanceParams::seed, "random seed of the random cases"},
      {"quick", "", 0, 0, &ConformanceParams::quick, "fewer, smaller cases"},
      {"validation", "", 0, 0, &ConformanceParams::validation, "enable the Khronos validation layer when installed"},
  };
  return table;
}
}  // namespace

int cmd_conformance(const std::vector<std::string>& args) {
  ConformanceParams cp;
  ArgParser p("conformance", "conformance [--device N] [--seed S] [--quick] [--data DIR]",
              "Run every kernel on the CPU backend and on a Vulkan device over random and real inputs; print a table.\n"
              "Exits 1 when any kernel exceeds its tolerance.");
  p.option("data", "DIR", "shared data folder with real songs and clips (default: ../shared/data if present)");
  p.params(bind_params("conformance", cp));
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  compute::BackendOptions o;
  o.choice = compute::BackendChoice::Vulkan;
  o.device = cp.device;
  o.validation = cp.validation;
  auto cpu = compute::make_cpu_backend();
  auto vkb = compute::make_vulkan_backend(o);
  compute::ConformanceOptions co;
  co.seed = static_cast<unsigned>(cp.seed);
  co.quick = cp.quick;
  const auto real = conformance_real_inputs(p.maybe("data").value_or(default_data_dir()), co.quick);
  throw_if_interrupted();
  std::printf("cpu vs vulkan on %s\n", vkb->device_name().c_str());
  auto rows = compute::run_conformance(*cpu, *vkb, co, real);
  std::fputs(compute::format_conformance(rows).c_str(), stdout);
  int failed = 0;
  for (auto& r : rows) failed += !r.pass();
  std::printf("%zu passed, %d failed\n", rows.size() - failed, failed);
  return failed ? 1 : 0;
}

}  // namespace dg::cli
