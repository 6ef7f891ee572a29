// Loudness after ITU-R BS.1770 / EBU R128, measured by libavfilter's ebur128 filter: the
// integrated loudness of a whole song and its momentary loudness (400 ms windows every 100 ms).
#pragma once
#include <string>
#include <vector>

namespace dg {

struct Loudness {
  static constexpr double kFloorLufs = -70.0;  // R128's absolute gate: silence reads as this
  double integrated_lufs = kFloorLufs;         // gated integrated loudness, I
  double range_lu = 0;                         // loudness range, LRA
  double momentary_rate = 10;                  // M values per second
  std::vector<float> momentary_lufs;           // M, each over the 400 ms that end at (i + 1) / rate s
  // M at time t (s), interpolated, floored at kFloorLufs.
  double momentary_at(double t) const;
};

// `interleaved` holds `channels` (1 or 2) float channels at `sample_rate`; `name` names the
// source in errors. Throws dg::Error(Internal) if libavfilter cannot build the meter.
Loudness measure_loudness(const std::vector<float>& interleaved, int sample_rate, int channels, const std::string& name);

}  // namespace dg
