// dancegraph beats SONG [--format txt|json] [-o FILE]
#include <cstdio>
#include <nlohmann/json.hpp>

#include "compute/error.h"
#include "host/cli/command_common.h"
#include "host/music/analysis.h"
#include "host/music/music_json.h"
#include "host/util/atomic_file.h"

namespace dg::cli {

int cmd_beats(const std::vector<std::string>& args) {
  MusicParams mp;
  ParamTable table("music analysis");
  mp.describe(table);
  ArgParser p("beats", "beats SONG [--format txt|json] [-o FILE] [options]",
              "Beat tracking, bar structure and intensity of a song (any format FFmpeg decodes).\n"
              "txt: one beat time in seconds per line. json: tempo, beats, downbeats, meter, ASC_beat and\n"
              "ASC_intensity on a stated time grid, and the parameters used.");
  p.option("format", "txt|json", "output format", "txt");
  p.option("o", "FILE", "write to FILE instead of standard output");
  p.option("grid-fps", "FPS", "frame rate of the ASC_beat / ASC_intensity grid in json", "30");
  p.flag("quiet", "no warnings on stderr");
  add_backend_options(p);
  p.params(table);
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (p.positional().size() != 1) throw usage_error("beats: expected one SONG argument (see dancegraph beats --help)");
  const std::string format = p.get("format");
  if (format != "txt" && format != "json") throw usage_error("beats: --format must be txt or json, not '" + format + "'");
  const double grid_fps = p.get_double("grid-fps", 1, 1000);
  auto backend = compute::make_backend(backend_options(p));
  MusicFeatures mf = analyze_music_file(p.positional()[0], mp, *backend);
  if (!p.has("quiet"))
    for (auto& w : mf.warnings) std::fprintf(stderr, "dancegraph beats: warning: %s\n", w.c_str());
  std::string text;
  if (format == "txt") {
    char line[64];
    for (double b : mf.beats) {
      std::snprintf(line, sizeof line, "%.4f\n", b);
      text += line;
    }
  } else {
    nlohmann::json j = music_to_json(mf, grid_fps);
    j["song"] = p.positional()[0];
    j["backend"] = backend->name();
    j["parameters"] = table.to_json();
    text = j.dump(1) + "\n";
  }
  if (auto out = p.maybe("o")) write_file_atomic(*out, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
}

}  // namespace dg::cli
