// The loudness meter against BS.1770's reference points: a full-scale 997 Hz sine reads
// -3.01 LUFS on one channel, a channel pair adds 3.01 LU, and silence reads as the floor.
#include <gtest/gtest.h>

#include <cmath>

#include "host/io/loudness.h"

namespace dg {
namespace {

std::vector<float> sine(double amplitude, double seconds, int rate, int channels) {
  std::vector<float> x(static_cast<size_t>(seconds * rate) * channels);
  for (size_t i = 0; i < x.size() / channels; ++i)
    for (int c = 0; c < channels; ++c)
      x[i * channels + c] = static_cast<float>(amplitude * std::sin(2 * M_PI * 997.0 * double(i) / rate));
  return x;
}

TEST(Loudness, ASineReadsAsBs1770Says) {
  const Loudness mono = measure_loudness(sine(0.1, 5, 48000, 1), 48000, 1, "sine");
  EXPECT_NEAR(mono.integrated_lufs, -23.01, 0.1);
  const Loudness stereo = measure_loudness(sine(0.1, 5, 44100, 2), 44100, 2, "sine");
  EXPECT_NEAR(stereo.integrated_lufs, -20.0, 0.1);
  // Any analysis rate: the meter resamples to its 48 kHz.
  const Loudness low = measure_loudness(sine(0.1, 5, 22050, 1), 22050, 1, "sine");
  EXPECT_NEAR(low.integrated_lufs, -23.01, 0.15);
  EXPECT_EQ(mono.momentary_lufs.size(), 50u);  // every 100 ms
  EXPECT_NEAR(mono.momentary_at(2.5), -23.01, 0.1);
}

TEST(Loudness, MomentaryFollowsTheLevelAndSilenceIsTheFloor) {
  std::vector<float> x = sine(0.01, 4, 48000, 1);
  const std::vector<float> loud = sine(0.1, 4, 48000, 1);
  x.insert(x.end(), loud.begin(), loud.end());
  const Loudness l = measure_loudness(x, 48000, 1, "steps");
  EXPECT_NEAR(l.momentary_at(2.0), -43.0, 0.2);
  EXPECT_NEAR(l.momentary_at(6.0), -23.0, 0.2);
  // Ungated, the mean is -26 LUFS; the relative gate (10 LU below that) leaves out the quiet
  // half's blocks, so I is the loud half's (a block straddling the step lowers it a little).
  EXPECT_NEAR(l.integrated_lufs, -23.0, 0.3);
  const Loudness s = measure_loudness(std::vector<float>(48000 * 2, 0.0f), 48000, 1, "silence");
  EXPECT_EQ(s.integrated_lufs, Loudness::kFloorLufs);
  EXPECT_EQ(s.momentary_at(1.0), Loudness::kFloorLufs);
}

}  // namespace
}  // namespace dg
