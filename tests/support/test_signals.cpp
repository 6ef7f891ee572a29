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
