// dancegraph motion CLIP.bvh|DIR... [--json] [-o FILE]
#include <cstdio>
#include <nlohmann/json.hpp>

#include "host/util/error.h"
#include "host/cli/option_groups.h"
#include "host/cli/subcommands.h"
#include "host/util/interrupt.h"
#include "host/motion/figures.h"
#include "host/motion/motion.h"
#include "host/util/atomic_file.h"

namespace dg::cli {

int cmd_motion(const std::vector<std::string>& args) {
  MotionParams mp;
  ArgParser p("motion", "motion CLIP.bvh|DIR... [--json] [-o FILE]",
              "Motion analysis of BVH clips: skeleton, frame rate, duration, the body-model mapping, keyframe\n"
              "times per hand, and with --json the per-frame MC_stop and MC_intensity.");
  p.flag("json", "JSON output with per-frame features");
  p.option("o", "FILE", "write to FILE instead of standard output");
  add_motion_options(p, mp);
  p.parse(args);
  if (p.help_requested()) return std::puts(p.help().c_str()), 0;
  if (p.positional().empty()) throw usage_error("motion: expected at least one BVH file or folder");
  apply_motion_options(p, mp);
  nlohmann::json all = nlohmann::json::array();
  std::string text;
  for (auto& path : find_bvh_files(p.positional())) {
    throw_if_interrupted();
    MotionClip c = load_motion_clip(path, mp);
    for (auto& w : c.warnings) std::fprintf(stderr, "dancegraph motion: warning: %s\n", w.c_str());
    nlohmann::json j;
    j["path"] = path;
    j["joints"] = c.skeleton.joints.size();
    j["root"] = c.skeleton.joints[0].name;
    j["source_fps"] = c.source_fps;
    j["fps"] = c.fps;
    j["frames"] = c.size();
    j["duration_s"] = c.duration();
    j["units"] = c.mapping.units;
    j["up_axis"] = c.mapping.z_up ? "Z" : "Y";
    nlohmann::json map;
    for (int k = 0; k < kModelJoints; ++k) map[kModelJointNames[k]] = c.skeleton.joints[c.mapping.joint[k]].name;
    for (int s = 0; s < 2; ++s)
      if (c.mapping.clavicle[s] >= 0) map[s ? "right_clavicle" : "left_clavicle"] = c.skeleton.joints[c.mapping.clavicle[s]].name;
    j["mapping"] = map;
    // The viewer's figures (figures.h), from the joint positions: the same as a dance reports, so
    // that any BVH (a dance's output, on any rig) can be measured alike. Not the repeat fraction:
    // it compares all pairs of frames, minutes on a long take (library_figures bounds it alike).
    FigureParams no_repeats;
    no_repeats.repeat_min_gap = 1e9;
    const MotionFigures fig = motion_figures(c.poses, c.fps, 0, no_repeats);
    j["figures"] = {{"body_height_m", fig.body_height}, {"energy_h_per_s", fig.energy}, {"still_fraction", fig.still_fraction},
                    {"foot_slide_h_per_s", fig.foot_slide}, {"root_speed_p999_h_per_s", fig.root_speed_p999},
                    {"ankle_accel_p999_h_per_s2", fig.ankle_accel_p999},
                    {"foot_sink_h", fig.foot_sink}, {"pfc", fig.pfc}};
    for (int h = 0; h < 2; ++h) {
      std::vector<double> t;
      for (int f : c.keyframes[h]) t.push_back(f / c.fps);
      j[h ? "keyframes_right_s" : "keyframes_left_s"] = t;
    }
    if (p.has("json")) {
      j["mc_stop"] = c.mc_stop;
      j["mc_intensity"] = c.mc_intensity;
      all.push_back(j);
    } else {
      char line[1024];
      std::snprintf(line, sizeof line, "%s: %zu joints (root %s), %.1f fps -> %.1f fps, %zu frames, %.2f s, units %s, %s-up\n",
                    path.c_str(), c.skeleton.joints.size(), c.skeleton.joints[0].name.c_str(), c.source_fps, c.fps,
                    c.size(), c.duration(), c.mapping.units.c_str(), c.mapping.z_up ? "Z" : "Y");
      text += line;
      text += "  mapping:";
      for (auto& [k, v] : map.items()) text += " " + k + "=" + v.get<std::string>();
      text += "\n";
      std::snprintf(line, sizeof line,
                    "  figures: body height %.2f m, energy %.2f h/s, still %.2f, foot slide %.2f h/s, an ankle %.1f cm at most "
                    "under where it rests, root speed p99.9 %.2f h/s, ankle acceleration p99.9 %.0f h/s^2, PFC %.2f\n",
                    fig.body_height, fig.energy, fig.still_fraction, fig.foot_slide, 100 * fig.foot_sink * fig.body_height,
                    fig.root_speed_p999, fig.ankle_accel_p999, fig.pfc);
      text += line;
      for (int h = 0; h < 2; ++h) {
        text += h ? "  right-hand keyframes (s):" : "  left-hand keyframes (s):";
        for (int f : c.keyframes[h]) {
          std::snprintf(line, sizeof line, " %.2f", f / c.fps);
          text += line;
        }
        text += "\n";
      }
    }
  }
  if (p.has("json")) text = nlohmann::json{{"clips", all}, {"parameters", bind_params("motion analysis", mp).to_json()}}.dump(1) + "\n";
  if (auto out = p.maybe("o")) write_file_atomic(*out, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
}

}  // namespace dg::cli
