#include "tests/support/test_signals.h"

#include <algorithm>
#include <cmath>

namespace dg::test {

std::vector<float> click_track(const std::vector<double>& times, double length, int rate) {
  std::vector<float> x(static_cast<size_t>(length * rate), 0.0f);
  for (double t : times) {
    const size_t a = static_cast<size_t>(t * rate);
    for (size_t i = 0; i < static_cast<size_t>(0.01 * rate) && a + i < x.size(); ++i)
      x[a + i] += static_cast<float>(0.8 * std::sin(2 * M_PI * 1000.0 * i / rate) * std::exp(-double(i) / (0.003 * rate)));
  }
  return x;
}

std::vector<double> ramp_beats(double bpm0, double bpm1, double t0, double length) {
  std::vector<double> b;
  double t = t0;
  while (t < length - 0.2) {
    b.push_back(t);
    const double bpm = bpm0 + (bpm1 - bpm0) * t / length;
    t += 60.0 / bpm;
  }
  return b;
}

std::vector<float> chord_song(double bpm, int meter, int bars, int rate, std::vector<double>* beats,
                              std::vector<double>* downbeats) {
  const double beat = 60.0 / bpm, start = 0.5;
  const double length = start + bars * meter * beat + 1.0;
  std::vector<double> x(static_cast<size_t>(length * rate), 0.0);
  const int roots[4] = {48, 45, 41, 43};
  const int chords[4][3] = {{60, 64, 67}, {57, 60, 64}, {53, 57, 60}, {55, 59, 62}};
  auto hz = [](int n) { return 440.0 * std::pow(2.0, (n - 69) / 12.0); };
  auto add = [&](double t0, double dur, auto&& f) {
    const size_t a = static_cast<size_t>(t0 * rate), b = std::min(x.size(), static_cast<size_t>((t0 + dur) * rate));
    for (size_t i = a; i < b; ++i) x[i] += f(double(i - a) / rate);
  };
  for (int bar = 0; bar < bars; ++bar) {
    const int c = bar % 4;
    for (int q = 0; q < meter; ++q) {
      const double t = start + (bar * meter + q) * beat;
      if (beats) beats->push_back(t);
      if (q == 0 && downbeats) downbeats->push_back(t);
      add(t, 0.25, [&](double u) { return 0.8 * std::exp(-u * 14) * std::sin(2 * M_PI * (50 + 90 * std::exp(-u * 30)) * u); });
      add(t, beat, [&](double u) {
        double v = 0;
        for (int h = 1; h <= 3; ++h) v += std::sin(2 * M_PI * hz(roots[c]) * h * u) / h;
        return 0.2 * std::exp(-u * 3) * v;
      });
      for (int k = 0; k < 3; ++k)
        add(t, beat, [&](double u) { return 0.08 * std::min(1.0, u / 0.02) * std::exp(-u * 2) * std::sin(2 * M_PI * hz(chords[c][k]) * u); });
    }
  }
  double peak = 1e-9;
  for (double v : x) peak = std::max(peak, std::abs(v));
  std::vector<float> out(x.size());
  for (size_t i = 0; i < x.size(); ++i) out[i] = static_cast<float>(0.8 * x[i] / peak);
  return out;
}

namespace {

double midi_hz(int n) { return 440.0 * std::pow(2.0, (n - 69) / 12.0); }

// Mixes sounds into a buffer; normalises to a peak of 0.8 on output.
struct Mixer {
  int rate;
  std::vector<double> x;
  Mixer(double length, int r) : rate(r), x(static_cast<size_t>(length * r), 0.0) {}
  template <class F>
  void add(double t0, double dur, F&& f) {
    const size_t a = static_cast<size_t>(std::max(0.0, t0) * rate), b = std::min(x.size(), static_cast<size_t>((t0 + dur) * rate));
    for (size_t i = a; i < b; ++i) x[i] += f(double(i - a) / rate);
  }
  void kick(double t, double gain) {
    add(t, 0.25, [&](double u) { return gain * std::exp(-u * 14) * std::sin(2 * M_PI * (50 + 90 * std::exp(-u * 30)) * u); });
  }
  void hat(double t, double gain, double decay) {
    // Deterministic noise: a sum of high partials with scrambled phases.
    add(t, 0.08, [&](double u) {
      double v = 0;
      for (int k = 0; k < 12; ++k) v += std::sin(2 * M_PI * (5000 + 731.0 * k) * u + 1.7 * k * k);
      return gain * std::exp(-u * decay) * v / 12;
    });
  }
  void snare(double t, double gain) {
    // A body at 180 Hz and a rattle of noise from 1.8 kHz up (deterministic, as the hat's).
    add(t, 0.15, [&](double u) {
      double v = 0.5 * std::sin(2 * M_PI * 180 * u) * std::exp(-u * 40);
      for (int k = 0; k < 24; ++k) v += std::sin(2 * M_PI * (1800 + 317.0 * k) * u + 2.3 * k * k) * std::exp(-u * 25) / 12;
      return gain * v;
    });
  }
  void tone(double t, double dur, int note, double gain, int harmonics, double decay) {
    add(t, dur, [&](double u) {
      double v = 0;
      for (int h = 1; h <= harmonics; ++h) v += std::sin(2 * M_PI * midi_hz(note) * h * u) / h;
      // A 10 ms attack and release: a tone cut off mid-wave would click like an onset.
      return gain * std::min({1.0, u / 0.01, (dur - u) / 0.01}) * std::exp(-u * decay) * v;
    });
  }
  std::vector<float> out() const {
    double peak = 1e-9;
    for (double v : x) peak = std::max(peak, std::abs(v));
    std::vector<float> o(x.size());
    for (size_t i = 0; i < x.size(); ++i) o[i] = static_cast<float>(0.8 * x[i] / peak);
    return o;
  }
};

const int kRoots[4] = {48, 45, 41, 43};
const int kChords[4][3] = {{60, 64, 67}, {57, 60, 64}, {53, 57, 60}, {55, 59, 62}};

}  // namespace

MetreSong metre_song(double bpm, const std::vector<MetreSection>& sections, int rate) {
  const double beat = 60.0 / bpm, start = 0.5;
  double length = start + 1.0;
  for (const MetreSection& s : sections) length += s.bars * s.beats_per_bar * beat;
  Mixer m(length, rate);
  MetreSong song;
  double t = start;
  int bar_index = 0;
  for (const MetreSection& s : sections) {
    for (int bar = 0; bar < s.bars; ++bar, ++bar_index) {
      const int c = bar_index % 4;
      for (int q = 0; q < s.beats_per_bar; ++q, t += beat) {
        song.beats.push_back(t);
        if (q == 0) song.downbeats.push_back(t);
        m.kick(t, q == 0 ? 0.9 : 0.5);
        m.tone(t, beat, kRoots[c], 0.2, 3, 3);
        for (int k = 0; k < 3; ++k) m.tone(t, beat, kChords[c][k], 0.07, 1, 2);
        for (int d = 0; d < s.subdivision; ++d) m.hat(t + d * beat / s.subdivision, d == 0 ? 0.25 : 0.18, 60);
      }
    }
  }
  song.samples = m.out();
  return song;
}

namespace {

// Bars of four at `bpm`, their beats and downbeats recorded, `on_beat(mixer, time, chord, q)`
// adding each beat's sounds (q: the beat's place in its bar, 0-3); the mixer is returned for more
// layers.
template <class OnBeat>
Mixer four_four_bars(double bpm, int bars, int rate, MetreSong& song, OnBeat&& on_beat) {
  const double beat = 60.0 / bpm, start = 0.5;
  Mixer m(start + bars * 4 * beat + 1.0, rate);
  for (int i = 0; i < bars * 4; ++i) {
    const double t = start + i * beat;
    song.beats.push_back(t);
    if (i % 4 == 0) song.downbeats.push_back(t);
    on_beat(m, t, (i / 4) % 4, i % 4);
  }
  return m;
}

}  // namespace

MetreSong offbeat_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int c, int) {
    mix.kick(t, 0.6);
    mix.tone(t, beat, kRoots[c], 0.15, 3, 3);
    // The off-beat: a loud open hat and a bright chord stab.
    mix.hat(t + beat / 2, 0.9, 15);
    for (int k = 0; k < 3; ++k) mix.tone(t + beat / 2, 0.12, kChords[c][k] + 12, 0.25, 4, 25);
  });
  song.samples = m.out();
  return song;
}

MetreSong backbeat_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int, int q) {
    if (q % 2 == 0) mix.kick(t, 0.7);
    else mix.snare(t, 0.6);
    mix.tone(t, beat, kRoots[0], 0.15, 3, 3);
    for (int k = 0; k < 3; ++k) mix.tone(t, beat, kChords[0][k], 0.06, 1, 2);
    for (int d = 0; d < 2; ++d) mix.hat(t + d * beat / 2, 0.15, 60);
  });
  song.samples = m.out();
  return song;
}

MetreSong slow_backbeat_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int c, int q) {
    if (q % 2 == 0) mix.kick(t, 0.7);
    else mix.snare(t, 0.6);
    mix.tone(t, beat / 2, kRoots[c], 0.15, 3, 3);
    const double off = t + beat / 2;
    mix.tone(off, beat / 2, kRoots[c], 0.15, 3, 3);
    for (int k = 0; k < 3; ++k) mix.tone(off, 0.12, kChords[c][k] + 12, 0.25, 4, 25);
    mix.hat(off, 0.2, 40);
  });
  song.samples = m.out();
  return song;
}

MetreSong three_beat_chords_backbeat_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  int i = 0;  // the beat's index in the song: the chord changes every third
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int, int q) {
    const int c = (i++ / 3) % 4;
    if (q % 2 == 0) mix.kick(t, 0.7);
    else mix.snare(t, 0.6);
    mix.tone(t, beat, kRoots[c], 0.15, 3, 3);
    for (int k = 0; k < 3; ++k) mix.tone(t, beat, kChords[c][k], 0.06, 1, 2);
    for (int d = 0; d < 2; ++d) mix.hat(t + d * beat / 2, 0.15, 60);
  });
  song.samples = m.out();
  return song;
}

MetreSong passing_chord_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int c, int q) {
    // The kick on 1 and on the off-beat after 3 (1, 3-and: the pop and rock pattern), the snare on 2
    // and 4: no kick on beat 3 for the bars of two to be heard in.
    if (q == 0) mix.kick(t, 0.7);
    if (q == 2) mix.kick(t + beat / 2, 0.7);
    if (q % 2 == 1) mix.snare(t, 0.6);
    // Beat 3 borrows the chord a fourth up (I IV I: C F C), the other beats keep the bar's.
    const int shift = q == 2 ? 5 : 0;
    mix.tone(t, beat, kRoots[c] + shift, 0.15, 3, 3);
    for (int k = 0; k < 3; ++k) mix.tone(t, beat, kChords[c][k] + shift, 0.06, 1, 2);
    for (int d = 0; d < 2; ++d) mix.hat(t + d * beat / 2, 0.15, 60);
  });
  song.samples = m.out();
  return song;
}

MetreSong swing_after_straight_intro_song(double bpm, int intro_bars, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int c, int) {
    const int bar = static_cast<int>(song.beats.size() - 1) / 4;  // four_four_bars has noted this beat
    mix.tone(t, beat, kRoots[c], 0.15, 3, 3);
    if (bar < intro_bars) {
      // Straight: the kick and a chord on every beat, soft hats on the eighths.
      mix.kick(t, 0.7);
      for (int k = 0; k < 3; ++k) mix.tone(t, 0.2, kChords[c][k] + 12, 0.15, 4, 20);
      for (int d = 0; d < 2; ++d) mix.hat(t + d * beat / 2, 0.12, 60);
    } else {
      // Swung: a soft kick on the beat, the ride, a loud hat and a chord stab on the swung eighth.
      mix.kick(t, 0.35);
      mix.hat(t, 0.25, 30);
      const double swung = t + 2 * beat / 3;
      mix.hat(swung, 0.9, 15);
      for (int k = 0; k < 3; ++k) mix.tone(swung, 0.12, kChords[c][k] + 12, 0.3, 4, 25);
    }
  });
  song.samples = m.out();
  return song;
}

MetreSong texture_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int, int) {
    mix.kick(t, 0.6);
    for (int d = 0; d < 2; ++d) mix.hat(t + d * beat / 2, 0.15, 60);
    for (int k = 0; k < 3; ++k) mix.tone(t, beat, kChords[0][k], 0.08, 1, 1);
  });
  // In odd bars a wash of noise above chroma-max-hz (40 partials from 3 to 8 kHz with scrambled
  // phases, as the hat's), faded in and out over 100 ms: no pitch class changes, and the onset it
  // makes is slow; the spectral envelope changes at every bar line.
  for (size_t b = 1; b < song.downbeats.size(); b += 2) {
    const double t0 = song.downbeats[b], len = 4 * beat;
    m.add(t0, len, [&](double u) {
      double v = 0;
      for (int k = 0; k < 40; ++k) v += std::sin(2 * M_PI * (3000 + 127.0 * k) * u + 1.3 * k * k);
      return 0.3 * std::min({1.0, u / 0.1, (len - u) / 0.1}) * v / 40;
    });
  }
  song.samples = m.out();
  return song;
}

MetreSong hemiola_song(double bpm, int bars, int rate) {
  const double beat = 60.0 / bpm;
  MetreSong song;
  Mixer m = four_four_bars(bpm, bars, rate, song, [&](Mixer& mix, double t, int c, int) {
    mix.kick(t, 0.7);
    mix.tone(t, beat, kRoots[c], 0.2, 3, 3);
    for (int k = 0; k < 3; ++k) mix.tone(t, beat, kChords[c][k], 0.07, 1, 2);
  });
  // Three strokes every two beats, as loud as the kicks: a woodblock-like tone.
  for (double t = song.beats.front(); t < song.beats.back() + beat - 0.01; t += 2 * beat / 3) m.tone(t, 0.1, 84, 0.5, 2, 40);
  song.samples = m.out();
  return song;
}

MusicFeatures analyse_on_cpu(const std::vector<float>& samples) {
  auto cpu = compute::make_cpu_backend();
  return analyze_music(samples, MusicParams{}, *cpu, "test");
}

double worst_miss(const std::vector<double>& truth, const std::vector<double>& est, double from) {
  double worst = 0;
  for (double t : truth) {
    if (t < from) continue;
    double d = 1e9;
    for (double e : est) d = std::min(d, std::abs(e - t));
    worst = std::max(worst, d);
  }
  return worst;
}

double beat_f_measure(const std::vector<double>& ref, const std::vector<double>& est, double window) {
  if (ref.empty() || est.empty()) return 0;
  // Greedy one-to-one matching in time order (equivalent to mir_eval's for well-separated beats).
  std::vector<bool> used(est.size(), false);
  int hits = 0;
  for (double r : ref) {
    int best = -1;
    double bd = window;
    for (size_t j = 0; j < est.size(); ++j)
      if (!used[j] && std::abs(est[j] - r) <= bd) bd = std::abs(est[j] - r), best = static_cast<int>(j);
    if (best >= 0) used[best] = true, ++hits;
  }
  const double p = double(hits) / est.size(), r = double(hits) / ref.size();
  return p + r > 0 ? 2 * p * r / (p + r) : 0;
}

}  // namespace dg::test
