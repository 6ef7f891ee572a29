// The embedded demo song, synthesised by the project: drums, bass, chords and a melody at a known
// tempo and meter, a chord change on every bar, a quieter first half and a louder second half.
#pragma once
#include <vector>

namespace dg::assets {

struct DemoSong {
  int sample_rate = 44100;
  int channels = 2;
  std::vector<float> samples;     // interleaved stereo
  double tempo_bpm = 120;
  int meter = 4;
  std::vector<double> beats;      // s, exact
  std::vector<double> downbeats;  // s, exact
  double quiet_until = 0;         // s: end of the quieter section
};

DemoSong make_demo_song();

}  // namespace dg::assets
