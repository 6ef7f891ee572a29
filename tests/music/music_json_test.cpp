// The music json: every field, the grid it states, and ASC_beat placed on it at the beats.
#include <gtest/gtest.h>

#include "host/music/music_json.h"

namespace dg {
namespace {

TEST(MusicJson, StatesItsGridAndPlacesBeatsOnIt) {
  MusicFeatures mf;
  mf.duration = 2.0;
  mf.tempo_bpm = 120;
  mf.meter = 4;
  mf.beats = {0.5, 1.0, 1.5};
  mf.beat_in_bar = {1, 2, 3};
  mf.downbeats = {0.5};
  mf.chord_change = {0.3, 0.1, 0.2};
  mf.asc_beat = {1.5, 0.5, 1.0};
  mf.frame_rate = 10;
  mf.frame_time0 = 0;
  mf.intensity.resize(20);
  for (int i = 0; i < 20; ++i) mf.intensity[i] = static_cast<float>(i);
  const auto j = music_to_json(mf, 4);
  for (const char* k : {"duration_s", "silent", "tempo_bpm", "meter", "beats_s", "beat_in_bar", "downbeats_s", "chord_change",
                        "asc_beat_at_beats", "grid", "asc_beat", "asc_intensity", "warnings"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["grid"]["fps"], 4.0);
  EXPECT_EQ(j["grid"]["frames"], 8);
  ASSERT_EQ(j["asc_beat"].size(), 8u);
  // Beats at 0.5, 1.0 and 1.5 s are frames 2, 4 and 6 of a 4 fps grid.
  const std::vector<float> want = {0, 0, 1.5f, 0, 0.5f, 0, 1.0f, 0};
  EXPECT_EQ(j["asc_beat"].get<std::vector<float>>(), want);
  // ASC_intensity interpolated from its 10 Hz frames: frame i of the grid is at i / 4 s.
  EXPECT_NEAR(j["asc_intensity"][3].get<double>(), 7.5, 1e-6);
  EXPECT_EQ(j["downbeats_s"].get<std::vector<double>>(), std::vector<double>{0.5});
}

}  // namespace
}  // namespace dg
