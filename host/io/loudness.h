// Loudness after ITU-R BS.1770 / EBU R128, measured by libavfilter's ebur128 filter: the
// integrated loudness of a whole song and its momentary loudness (400 ms windows every 100 ms).
#pragma once
#include <cstddef>
#include <memory>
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

// The meter fed block by block, so that a long song need not be held: push() interleaved frames
// of `channels` (1 or 2) at `sample_rate`, in any block sizes, then finish() once. `name` names
// the source in errors; throws dg::Error(Internal) if libavfilter cannot build the meter.
class LoudnessMeter {
 public:
  LoudnessMeter(int sample_rate, int channels, const std::string& name);
  ~LoudnessMeter();
  LoudnessMeter(const LoudnessMeter&) = delete;
  LoudnessMeter& operator=(const LoudnessMeter&) = delete;
  void push(const float* interleaved, size_t frames);
  Loudness finish();

 private:
  class Graph;
  std::unique_ptr<Graph> graph_;
  int sample_rate_, channels_;
  size_t blocks_ = 0;
};

// The whole of `interleaved` through a LoudnessMeter.
Loudness measure_loudness(const std::vector<float>& interleaved, int sample_rate, int channels, const std::string& name);

}  // namespace dg
