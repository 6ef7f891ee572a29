#pragma once
#include <nlohmann/json.hpp>

#include "host/music/analysis.h"

namespace dg {
// Tempo, beats, downbeats, meter and the two music features on a grid of `grid_fps`.
nlohmann::json music_to_json(const MusicFeatures& mf, double grid_fps);
}  // namespace dg
