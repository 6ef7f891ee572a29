// dancegraph: the command-line program. Each subcommand parses its options, runs, and reports
// any dg::Error once here, with its documented exit code.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "host/util/error.h"
#include "host/cli/commands.h"
#include "host/util/interrupt.h"

namespace {

void print_usage(FILE* f) {
  std::fprintf(f,
               "usage: dancegraph COMMAND [options]   (dancegraph COMMAND --help for its options)\n\n"
               "commands:\n"
               "  demo         render the embedded demo song and motion library to a video\n"
               "  dance        synthesise a dance for a song from a motion library (MP4, BVH, JSON, plot)\n"
               "  beats        beat tracking, bars and intensity of a song (txt or json)\n"
               "  motion       motion analysis of BVH clips: mapping, keyframes, MC_stop, MC_intensity\n"
               "  graph        build a motion graph from BVH clips and save it (.dgraph)\n"
               "  devices      list Vulkan devices and the one --backend auto picks\n"
               "  conformance  run every kernel on the CPU and a Vulkan device and compare\n"
               "\n"
               "exit codes: 0 success, 1 bad input file, 2 usage error, 3 Vulkan/device error,\n"
               "            4 output not written, 70 internal error (a bug: please report it), 130 interrupted\n");
}

}  // namespace

int main(int argc, char** argv) {
  dg::install_interrupt_handler();
  if (argc < 2) {
    print_usage(stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "-h" || cmd == "--help" || cmd == "help") {
    print_usage(stdout);
    return 0;
  }
  std::vector<std::string> args(argv + 2, argv + argc);
  try {
    return dg::cli::run_command(cmd, args);
  } catch (const dg::Error& e) {
    const bool bug = e.kind() == dg::ErrorKind::Internal;
    std::fprintf(stderr, "dancegraph %s: %s: %s\n", cmd.c_str(), bug ? "internal error" : "error", e.what());
    if (e.kind() == dg::ErrorKind::Usage && !dg::cli::is_command(cmd)) print_usage(stderr);
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "dancegraph %s: error: out of memory\n", cmd.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dancegraph %s: internal error: %s\n", cmd.c_str(), e.what());
    return static_cast<int>(dg::ErrorKind::Internal);
  }
}
