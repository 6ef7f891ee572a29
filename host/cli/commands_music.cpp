// dancegraph beats SONG [--format txt|json] [-o FILE]
#include <cstdio>
#include <nlohmann/json.hpp>

#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/music/analysis.h"
#include "host/music/music_json.h"
#include "host/util/atomic_file.h"
#include "host/util/error.h"

namespace dg::cli {

namespace {
struct BeatsOutputParams {
  std::string format = "txt";
  double grid_fps = 30;
  static const std::vector<ParamDecl<BeatsOutputParams>>& params();
};

const std::vector<ParamDecl<BeatsOutputParams>>& BeatsOutputParams::params() {
  static const std::vector<ParamDecl<BeatsOutputParams>> table = {
      {"format", "", 0, 0, &BeatsOutputParams::format, "txt: one beat time per line (mir_eval, madmom); json: everything",
       {"txt", "json"}},
      {"grid-fps", "Hz", 1.0, 1000.0, &BeatsOutputParams::grid_fps, "frame rate of the ASC_beat / ASC_intensity grid in json"},
  };
  return table;
}

std::string beats_text(const MusicFeatures& mf) {
  std::string text;
  char line[64];
  for (double b : mf.beats) {
    std::snprintf(line, sizeof line, "%.4f\n", b);
    text += line;
  }
  return text;
}
}  // namespace

int cmd_beats(const std::vector<std::string>& args) {
  MusicParams mp;
  BeatsOutputParams out;
  BackendParams bp;
  ArgParser p("beats", "beats SONG [--format txt|json] [-o FILE] [options]",
              "Beat tracking, bar structure and intensity of a song (any format FFmpeg decodes).\n"
              "txt: one beat time in seconds per line. json: tempo, beats, downbeats, meter, ASC_beat and\n"
              "ASC_intensity on a stated time grid, and the parameters used.");
  p.option("o", "FILE", "write to FILE instead of standard output");
  p.flag("quiet", "no warnings on stderr");
  p.params(bind_params("output", out));
  add_backend_options(p, bp);
  p.params(bind_params("music analysis", mp));
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (p.positional().size() != 1) throw usage_error("beats: expected one SONG argument (see dancegraph beats --help)");
  auto backend = compute::make_backend(bp.options());
  MusicFeatures mf = analyze_music_file(p.positional()[0], mp, *backend);
  if (!p.has("quiet"))
    for (auto& w : mf.warnings) std::fprintf(stderr, "dancegraph beats: warning: %s\n", w.c_str());
  std::string text;
  if (out.format == "txt") {
    text = beats_text(mf);
  } else {
    nlohmann::json j = music_to_json(mf, out.grid_fps);
    j["song"] = p.positional()[0];
    j["backend"] = backend->name();
    j["parameters"] = bind_params("music analysis", mp).to_json();
    text = j.dump(1) + "\n";
  }
  if (auto o = p.maybe("o")) write_file_atomic(*o, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
}

}  // namespace dg::cli
