#include "assets/demo_song.h"

#include <cmath>
#include <cstdint>

namespace dg::assets {

namespace {

constexpr double kPi = 3.14159265358979323846;

double midi_hz(int note) { return 440.0 * std::pow(2.0, (note - 69) / 12.0); }

// Deterministic noise (xorshift), so the song is identical on every run and machine.
struct Noise {
  uint64_t s = 0x9E3779B97F4A7C15ull;
  double next() {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return double(s >> 11) / double(1ull << 53) * 2.0 - 1.0;
  }
};

}  // namespace

DemoSong make_demo_song() {
  DemoSong song;
  const int sr = song.sample_rate;
  const double beat = 60.0 / song.tempo_bpm;
  const double start = 0.5;    // first downbeat
  const int bars = 16;
  const int quiet_bars = 8;
  const double length = start + bars * 4 * beat + 1.5;
  const size_t n = static_cast<size_t>(length * sr);
  std::vector<double> mono(n, 0.0);
  for (int b = 0; b < bars * 4; ++b) {
    song.beats.push_back(start + b * beat);
    if (b % 4 == 0) song.downbeats.push_back(start + b * beat);
  }
  song.quiet_until = start + quiet_bars * 4 * beat;

  // I - vi - IV - V in C, one chord per bar: roots and triads (MIDI notes).
  const int roots[4] = {48, 45, 41, 43};
  const int triads[4][3] = {{60, 64, 67}, {57, 60, 64}, {53, 57, 60}, {55, 59, 62}};
  const int melody[4][4] = {{72, 76, 79, 76}, {69, 72, 76, 72}, {65, 69, 72, 77}, {67, 71, 74, 71}};
  Noise noise;
  auto add = [&](double t0, double dur, auto&& voice) {
    const size_t a = static_cast<size_t>(t0 * sr), b = std::min(n, static_cast<size_t>((t0 + dur) * sr));
    for (size_t i = a; i < b; ++i) mono[i] += voice(double(i - a) / sr);
  };
  for (int bar = 0; bar < bars; ++bar) {
    const bool loud = bar >= quiet_bars;
    const double g = loud ? 1.0 : 0.3;  // about -10 dB for the quiet half
    const int c = bar % 4;
    const double t_bar = start + bar * 4 * beat;
    // Chords: a soft pad over the whole bar.
    for (int k = 0; k < 3; ++k) {
      const double f = midi_hz(triads[c][k]);
      add(t_bar, 4 * beat, [&](double t) {
        const double env = std::min(1.0, t / 0.05) * std::exp(-t * 0.6);
        return g * 0.06 * env * (std::sin(2 * kPi * f * t) + 0.3 * std::sin(4 * kPi * f * t));
      });
    }
    for (int q = 0; q < 4; ++q) {
      const double tb = t_bar + q * beat;
      // Bass on every beat.
      const double fb = midi_hz(roots[c]);
      add(tb, beat, [&](double t) {
        const double env = std::min(1.0, t / 0.01) * std::exp(-t * 4.0);
        double v = 0;
        for (int h = 1; h <= 4; ++h) v += std::sin(2 * kPi * fb * h * t) / h;
        return g * 0.18 * env * v;
      });
      // A dance beat: kick on every beat, snare on 2 and 4 (softer in the quiet half).
      add(tb, 0.3, [&](double t) {
        const double f = 50 + 100 * std::exp(-t * 30);
        return g * 0.9 * std::exp(-t * 12) * std::sin(2 * kPi * f * t);
      });
      if (q == 1 || q == 3) {
        add(tb, 0.2, [&](double t) { return g * 0.45 * std::exp(-t * 22) * (noise.next() * 0.8 + 0.4 * std::sin(2 * kPi * 190 * t)); });
      }
      // Hi-hat on eighths.
      for (int e = 0; e < 2; ++e) {
        double prev = 0;
        add(tb + e * beat / 2, 0.06, [&](double t) {
          const double x = noise.next();
          const double hp = x - prev;
          prev = x;
          return g * (e ? 0.06 : 0.1) * std::exp(-t * 60) * hp;
        });
      }
      // Melody (loud half): one note per beat in the melody band of Eq. 7.
      if (loud) {
        const double fm = midi_hz(melody[c][q]);
        add(tb, beat * 0.9, [&](double t) {
          const double env = std::min(1.0, t / 0.02) * std::exp(-t * 2.5);
          return 0.16 * env * (std::sin(2 * kPi * fm * t) + 0.25 * std::sin(4 * kPi * fm * t));
        });
      }
    }
  }
  double peak = 0;
  for (double v : mono) peak = std::max(peak, std::abs(v));
  song.samples.resize(n * 2);
  for (size_t i = 0; i < n; ++i) {
    const float v = static_cast<float>(0.85 * mono[i] / peak);
    song.samples[2 * i] = song.samples[2 * i + 1] = v;
  }
  return song;
}

}  // namespace dg::assets
