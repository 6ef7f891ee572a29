#pragma once
#include <nlohmann/json.hpp>

#include "host/music/analysis.h"
#include "host/util/json_stream.h"

namespace dg {
// Tempo, beats, downbeats, meter and the two music features on a grid of `grid_fps`. Without
// `per_frame`, the grid's arrays (ASC_beat, ASC_intensity, momentary loudness) are left out: a
// three-hour song has 324,000 frames at 30 fps. With `deferred`, they are null in the document
// and made from `mf` (which must outlive the writing) as write_json reaches them, under `at`, the
// document's JSON pointer in the one it is written in.
nlohmann::json music_to_json(const MusicFeatures& mf, double grid_fps, bool per_frame = true,
                             DeferredArrays* deferred = nullptr, const std::string& at = "");
}  // namespace dg
