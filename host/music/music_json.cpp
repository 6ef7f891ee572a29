#include "host/music/music_json.h"

#include <cmath>

namespace dg {

nlohmann::json music_to_json(const MusicFeatures& mf, double grid_fps, bool per_frame, DeferredArrays* deferred,
                             const std::string& at) {
  nlohmann::json j;
  j["duration_s"] = mf.duration;
  j["silent"] = mf.silent;
  j["tempo_bpm"] = mf.tempo_bpm;
  j["meter"] = mf.meter;
  j["subdivision"] = mf.subdivision;
  j["downbeat_confidence"] = mf.downbeat_confidence;
  j["downbeat_confidence_is"] = "normalised margin of the chosen bar phase over the second best: erf(z / sqrt(2)), z the paired t statistic of the chosen phase's per-beat bar evidence over the runner-up phase's (the decoded bars shifted by a beat or more)";
  j["beats_s"] = mf.beats;
  j["beat_in_bar"] = mf.beat_in_bar;
  j["downbeats_s"] = mf.downbeats;
  j["chord_change"] = mf.chord_change;
  j["asc_beat_at_beats"] = mf.asc_beat;
  const size_t frames = static_cast<size_t>(std::ceil(mf.duration * grid_fps));
  j["grid"] = {{"fps", grid_fps}, {"frames", frames}, {"time_of_frame_i", "i / fps seconds"}};
  j["loudness"] = {{"integrated_lufs", mf.loudness.integrated_lufs}, {"range_lu", mf.loudness.range_lu}};
  if (per_frame) {
    // Each made as it is written: the grid's values one at a time, widened from float.
    using Emit = std::function<void(double)>;
    place_array(j, "/asc_beat", [&mf, grid_fps, frames](const Emit& emit) { mf.beat_grid(grid_fps, frames, emit); },
                deferred, at);
    place_array(j, "/asc_intensity", [&mf, grid_fps, frames](const Emit& emit) { mf.intensity_grid(grid_fps, frames, emit); },
                deferred, at);
    place_array(j, "/loudness/momentary_lufs",
                [&mf, grid_fps, frames](const Emit& emit) {
                  for (size_t i = 0; i < frames; ++i) emit(static_cast<float>(mf.loudness.momentary_at(i / grid_fps)));
                },
                deferred, at);
  } else {
    j["grid"]["arrays"] = "left out (--no-report-frames)";
  }
  j["onset_density_per_s"] = mf.onset_density;
  j["warnings"] = mf.warnings;
  return j;
}

}  // namespace dg
