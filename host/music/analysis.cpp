#include "host/music/analysis.h"

#include <algorithm>
#include <array>
#include <functional>
#include <memory>
#include <cmath>
#include <numeric>
#include <optional>

#include "host/util/error.h"
#include "host/music/frame_curves.h"
#include "host/io/audio.h"
#include "host/util/interrupt.h"
#include "host/util/large_pages.h"
#include "host/util/signal.h"

namespace dg {

const std::vector<ParamDecl<MusicParams>>& MusicParams::params() {
  static const std::vector<ParamDecl<MusicParams>> table = {
      {"sample-rate", "Hz", 8000, 48000, &MusicParams::sample_rate, "analysis sample rate"},
      {"nfft", "samples", 256, 8192, &MusicParams::nfft, "STFT window length (power of two)", {}, kPowerOfTwo},
      {"hop", "samples", 32, 2048, &MusicParams::hop, "STFT hop"},
      {"tempo-min", "BPM", 30.0, 300.0, &MusicParams::tempo_min, "slowest tempo considered"},
      {"tempo-max", "BPM", 30.0, 400.0, &MusicParams::tempo_max, "fastest tempo considered"},
      {"tempo-prior", "BPM", 30.0, 300.0, &MusicParams::tempo_prior, "centre of the tempo prior that resolves octave errors"},
      {"tempo-prior-width", "octaves", 0.1, 5.0, &MusicParams::tempo_prior_width, "width of the tempo prior"},
      {"tempo-window", "s", 2.0, 60.0, &MusicParams::tempo_window, "window of the local tempo estimate"},
      {"local-tempo-min", "", 0.5, 1.0, &MusicParams::local_tempo_min, "local period search: lowest multiple of the global period"},
      {"local-tempo-max", "", 1.0, 2.0, &MusicParams::local_tempo_max, "local period search: highest multiple of the global period"},
      {"local-tempo-lag-span", "", 1.0, 3.0, &MusicParams::local_tempo_lag_span, "local autocorrelation reaches 3 x this x the global period (room above local-tempo-max)"},
      {"tightness", "", 1.0, 10000.0, &MusicParams::tightness, "how strongly beat intervals keep to the local period"},
      {"chord-max-hz", "Hz", 100.0, 2000.0, &MusicParams::chord_max_hz, "upper edge of the chord-change band (Eq. 5-6)"},
      {"melody-min-hz", "Hz", 50.0, 4000.0, &MusicParams::melody_min_hz, "lower edge of the melody band (Eq. 7)"},
      {"melody-max-hz", "Hz", 100.0, 8000.0, &MusicParams::melody_max_hz, "upper edge of the melody band (Eq. 7)"},
      {"intensity-smooth", "s", 0.0, 10.0, &MusicParams::intensity_smooth, "Gaussian smoothing of ASC_intensity"},
      {"intensity-range-db", "dB", 10.0, 200.0, &MusicParams::intensity_range_db, "ASC_intensity is floored this far below its maximum (silence does not dominate the scale)"},
      {"lowest-band-hz", "Hz", 20.0, 500.0, &MusicParams::lowest_band_hz, "upper edge of the novelty's lowest octave band (kick, bass)"},
      {"low-band-hz", "Hz", 60.0, 1000.0, &MusicParams::low_band_hz, "upper edge of the kick-and-bass band that tells a beat from its off-beat"},
      {"high-band-hz", "Hz", 500.0, 8000.0, &MusicParams::high_band_hz, "lower edge of the snare-and-hat band whose onsets mark the backbeat"},
      {"swing-share", "", 0.05, 1.0, &MusicParams::swing_share,
       "an onset a third of a beat after the tracked beat, at least this share of the beat's and twice what lies two thirds after, marks the tracked beat a swung off-beat"},
      {"subdivision-floor", "", 0.0, 1.0, &MusicParams::subdivision_floor,
       "a beat counts as divided in three when both its thirds carry at least this share of its own onset (less is the beat's decay)"},
      {"chroma-min-hz", "Hz", 30.0, 1000.0, &MusicParams::chroma_min_hz, "lower edge of the beat-synchronous chroma (harmonic change at bar lines)"},
      {"chroma-max-hz", "Hz", 200.0, 8000.0, &MusicParams::chroma_max_hz, "upper edge of the beat-synchronous chroma"},
      {"bar-repetition-weight", "", 0.0, 10.0, &MusicParams::bar_repetition_weight,
       "weight of bar-length repetition (beats 4 and 8 apart alike, against 3 and 6) in the bar decoder, per standardised unit of harmonic change"},
      {"half-bar-weight", "", 0.0, 10.0, &MusicParams::half_bar_weight,
       "weight of the half-bar change (chroma of the two beats before a beat against the two it opens: beat 1 from beat 3) in the bar decoder, per standardised unit of harmonic change"},
      {"timbre-bar-weight", "", 0.0, 10.0, &MusicParams::timbre_bar_weight,
       "weight of the timbre change (spectral envelope of the two beats before a beat against the two it opens) in the bar decoder, per standardised unit of harmonic change"},
      {"backbeat-weight", "", 0.0, 10.0, &MusicParams::backbeat_weight,
       "weight of the backbeat (snare and hats on the weak beats) in the bar decoder, per standardised unit of harmonic change"},
      {"meter-change-cost", "", 0.0, 1000.0, &MusicParams::meter_change_cost,
       "the bar decoder's cost of a change of metre, in bars' worth of evidence x 2 (a clear bar scores about 2)"},
      {"novelty-mean-window", "s", 0.05, 2.0, &MusicParams::novelty_mean_window, "half-width of the moving mean the beat novelty is taken above"},
      {"onset-threshold", "", 0.01, 1.0, &MusicParams::onset_threshold,
       "onset density counts the peaks of D(t) above this fraction of its 95th percentile (relative, so a quiet song's onsets count)"},
      {"beat-floor", "", 0.0, 1.0, &MusicParams::beat_floor, "ASC_beat of a beat without chord change"},
      {"min-duration", "s", 0.5, 60.0, &MusicParams::min_duration, "shortest song analysed"},
      {"block-frames", "frames", 16, 1 << 20, &MusicParams::block_frames,
       "the spectral stages run over blocks of this many frames: their memory, never their results"},
      {"hold-chroma-s", "s", 0.0, 1e6, &MusicParams::hold_chroma_s,
       "songs up to this long keep each frame's chroma, spectral envelope and chord peaks (about 250 B a frame), and hold their onset and intensity curves after the analysis; longer ones decode again for the beat-synchronous features, and keep this long of those curves in memory and the rest in a temporary file: their memory and time, never their results"},
      {"timbre-floor-db", "dB", -160.0, 0.0, &MusicParams::timbre_floor_db,
       "the spectral envelope (the bar decoder's timbre change) is the log of band power plus that of a sine this far below the song's peak"},
      {"chroma-reference-db", "dB", -120.0, 0.0, &MusicParams::chroma_reference_db,
       "the chroma's log compression is relative to the bin power of a sine this far below the song's peak"},
  };
  return table;
}

const std::vector<ParamRule>& MusicParams::param_rules() {
  static const std::vector<ParamRule> rules = {{"tempo-min", "tempo-max"},
                                               {"melody-min-hz", "melody-max-hz"},
                                               {"local-tempo-min", "local-tempo-max"},
                                               {"chroma-min-hz", "chroma-max-hz"}};
  return rules;
}

namespace {

// Time of onset frame t. A sound starting at time c raises the log power of the frames whose
// window has just taken it in: Eq. 3's increase peaks at the frame whose window starts about
// 0.73 of a window before c; `lag` below is that offset, checked by the click-track tests (every
// beat within 10 ms in tests/music_test.cpp).
double onset_frame_time(double t, const MusicParams& p) {
  const double lag = 0.73 * p.nfft;  // samples from window start to the detected onset
  return (t * p.hop + lag) / p.sample_rate;
}

std::vector<double> autocorrelation(const std::vector<float>& x, size_t begin, size_t end, int max_lag) {
  std::vector<double> r(max_lag + 1, 0.0);
  for (int L = 0; L <= max_lag; ++L) {
    double s = 0;
    for (size_t t = begin + L; t < end; ++t) s += double(x[t]) * x[t - L];
    r[L] = s / std::max<double>(1, end - begin - L);
  }
  return r;
}

template <class T>
double parabolic_peak(const std::vector<T>& v, int i) {
  if (i <= 0 || i + 1 >= static_cast<int>(v.size())) return i;
  const double a = v[i - 1], b = v[i], c = v[i + 1];
  const double den = a - 2 * b + c;
  if (den >= 0) return i;
  return i + std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
}

// The largest value of `x` within `radius` samples of `centre` (0 where none lies inside).
float peak_near(const std::vector<float>& x, int64_t centre, int64_t radius) {
  const int64_t T = static_cast<int64_t>(x.size());
  float m = 0;
  for (int64_t u = std::max<int64_t>(0, centre - radius); u <= std::min(T - 1, centre + radius); ++u) m = std::max(m, x[u]);
  return m;
}

// The spectrogram frame whose window is centred at `time`: where a beat's strip starts.
int64_t strip_frame(double time, const MusicParams& p, int64_t frames) {
  return std::clamp<int64_t>(static_cast<int64_t>(std::llround((time * p.sample_rate - p.nfft / 2.0) / p.hop)), 0, frames - 1);
}

// Best beat period (in frames) over [lo, hi] by the autocorrelation plus half its value at twice
// the lag (a beat period is also a period of the bar level), weighted
// by a log-normal prior around `prior` frames.
double pick_period(const std::vector<double>& r, double lo, double hi, double prior, double width_octaves) {
  std::vector<double> score(r.size(), -1e300);
  int best = -1;
  for (int L = std::max(2, int(std::floor(lo))); L <= int(std::ceil(hi)) && L < int(r.size()); ++L) {
    double s = r[L];
    if (2 * L < int(r.size())) s += 0.5 * r[2 * L];
    const double oct = std::log2(L / prior) / width_octaves;
    score[L] = s * std::exp(-0.5 * oct * oct);
    if (best < 0 || score[L] > score[best]) best = L;
  }
  if (best < 0) return prior;
  return parabolic_peak(score, best);
}

}  // namespace

namespace {

// The analysis as named stages over one context (ACL's style): initialize_context, then spectral,
// intensity, tempo, beats and bars in turn, each reading what the earlier ones left.
struct MusicContext {
  const MusicParams& p;
  compute::Backend& backend;
  const std::string& name;
  MusicFeatures mf;
  int64_t samples = 0;              // of the song at the analysis rate
  double peak = 0;                  // its peak (the analysis divides by it)
  int64_t T = 0;                    // onset frames
  int F = 0;                        // spectrum bins
  double bin_hz = 0;
  FrameCurves curves;               // the spectral stages' per-frame results
  std::vector<float> band_novelty;  // D(t) and the per-octave novelty, equal parts
  std::vector<float> nov;           // beat-tracking novelty (unit standard deviation)
  std::vector<float> low_nov;       // the kick-and-bass band's novelty (unit standard deviation)
  std::vector<float> high_nov;      // the snare-and-hat band's novelty (unit standard deviation)
  double period = 0;                // global beat period, frames
  std::vector<double> local_period; // per frame
  std::vector<int64_t> beat_frames;
  // Hands the song's samples to a SpectralBlocks again: a long song's second pass (strip_sums).
  std::function<void(SpectralBlocks&)> feed;
  StripSums strips;  // the strips the final beats open (beats_stage), for the bars
};

// The onset frame nearest time t (s), within the song.
int64_t onset_frame_at(const MusicContext& c, double t) {
  return std::clamp<int64_t>(std::llround((t - c.mf.frame_time0) * c.mf.frame_rate), 0, c.T - 1);
}

// The song's level, from a first pass over it: the analysis normalises the peak so that the log
// compressions do not depend on it.
struct SongLevel {
  int64_t samples = 0;
  double peak = 0, energy = 0;
  void add(const float* x, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      peak = std::max(peak, double(std::abs(x[i])));
      energy += double(x[i]) * x[i];
    }
    samples += static_cast<int64_t>(n);
  }
};

MusicContext initialize_context(const SongLevel& level, const MusicParams& p, compute::Backend& backend, const std::string& name) {
  MusicContext c{p, backend, name, {}, 0, 0, 0, 0, 0, {}, {}, {}, {}, {}, 0, {}, {}, {}};
  MusicFeatures& mf = c.mf;
  mf.duration = double(level.samples) / p.sample_rate;
  validate_params("music analysis", p);
  if (mf.duration < p.min_duration)
    throw input_error(name + ": too short to analyse (" + std::to_string(mf.duration) + " s; at least " +
                      std::to_string(p.min_duration) + " s needed)");
  mf.frame_rate = double(p.sample_rate) / p.hop;
  mf.frame_time0 = onset_frame_time(0, p);
  const double rms = std::sqrt(level.energy / std::max<int64_t>(1, level.samples));
  if (rms < 1e-4) {
    mf.silent = true;
    mf.warnings.push_back(name + ": the song is silent (RMS " + std::to_string(20 * std::log10(rms + 1e-12)) +
                          " dBFS): no beats");
  }
  c.samples = level.samples;
  c.peak = level.peak;
  c.T = compute::spectrogram_frames(c.samples, p.nfft, p.hop);
  c.F = p.nfft / 2 + 1;
  c.bin_hz = double(p.sample_rate) / p.nfft;
  return c;
}

// Power spectrogram and onset components (Eq. 3-4) on the backend, block by block (`feed` hands
// the song's samples, in order, to the block stage), then the band novelty: equal parts of the
// paper's D(t) and the per-octave novelty, each scaled to unit mean.
void spectral_stage(MusicContext& c, std::function<void(SpectralBlocks&)> feed) {
  // A song up to hold-chroma-s keeps each frame's chroma, envelope and chord peaks (about 250 B a frame);
  // a longer one passes over the song again once its beats are known (strip_sums).
  const bool hold = double(c.samples) <= c.p.hold_chroma_s * c.p.sample_rate;
  SpectralBlocks blocks(c.p, c.backend, c.samples, c.peak, hold);
  feed(blocks);
  c.feed = std::move(feed);
  c.curves = blocks.finish();
  const int64_t T = c.T;
  const std::vector<float>& onset = c.curves.onset;
  const std::vector<float>& band = c.curves.band;
  double md = 0, mb = 0;
  for (int64_t t = 0; t < T; ++t) md += onset[t], mb += band[t];
  md = md > 0 ? T / md : 0;
  mb = mb > 0 ? T / mb : 0;
  c.band_novelty.assign(T, 0.0f);
  for (int64_t t = 0; t < T; ++t) c.band_novelty[t] = static_cast<float>(band[t] * mb + onset[t] * md);
  std::vector<float>().swap(c.curves.band);  // each per-frame curve is let go once read: a long song's memory
}

// Melody intensity (Eq. 7), floored at intensity-range-db below its maximum and smoothed.
void intensity_stage(MusicContext& c) {
  const MusicParams& p = c.p;
  std::vector<float>& intensity = c.curves.melody_db;
  const float top = *std::max_element(intensity.begin(), intensity.end());
  for (float& v : intensity) v = std::max(v, top - static_cast<float>(p.intensity_range_db));
  gaussian_smooth(intensity, p.intensity_smooth * c.mf.frame_rate);
}

// The song's mood: its loudness (BS.1770, on the source where the caller measured it) and its
// onset density, the peaks of D(t) at least 50 ms apart above onset-threshold x its 95th percentile.
void mood_stage(MusicContext& c, const Loudness& loudness) {
  MusicFeatures& mf = c.mf;
  mf.loudness = loudness;
  const std::vector<float>& D = c.curves.onset;
  if (D.empty()) return;
  const double bar = c.p.onset_threshold * percentile(D, 0.95);
  const int64_t radius = std::max<int64_t>(1, std::lround(0.05 * mf.frame_rate));
  int64_t peaks = 0;
  for (int64_t t = 0; t < c.T; ++t) {
    if (D[t] <= bar) continue;
    bool is_max = true;
    for (int64_t u = std::max<int64_t>(0, t - radius); u <= std::min(c.T - 1, t + radius) && is_max; ++u)
      if (D[u] > D[t] || (D[u] == D[t] && u < t)) is_max = false;
    peaks += is_max;
  }
  mf.onset_density = double(peaks) / mf.duration;
}

// Novelty: D(t) minus its local mean, half-wave rectified, unit standard deviation.
std::vector<float> beat_novelty(const std::vector<float>& band_novelty, double frame_rate, const MusicParams& p) {
  const int64_t T = static_cast<int64_t>(band_novelty.size());
  std::vector<float> nov = band_novelty;
  gaussian_smooth(nov, 0.01 * frame_rate);
  std::vector<float> local = nov;
  moving_average(local, static_cast<int>(p.novelty_mean_window * frame_rate));
  for (int64_t t = 0; t < T; ++t) nov[t] = std::max(0.0f, nov[t] - local[t]);
  double m = 0, s2 = 0;
  for (float v : nov) m += v;
  m /= std::max<int64_t>(1, T);
  for (float v : nov) s2 += (v - m) * (v - m);
  const double sd = std::sqrt(s2 / std::max<int64_t>(1, T));
  if (sd > 0)
    for (float& v : nov) v = static_cast<float>(v / sd);
  return nov;
}

// Local period over sliding windows, searched near the global one (tempo drift and changes).
std::vector<double> local_periods(const std::vector<float>& nov, double period, double frame_rate, const MusicParams& p) {
  const int64_t T = static_cast<int64_t>(nov.size());
  std::vector<double> local_period(T, period);
  const int win = static_cast<int>(p.tempo_window * frame_rate);
  const int step = static_cast<int>(frame_rate);
  if (win >= T) return local_period;
  std::vector<std::pair<double, double>> knots;  // (centre frame, period)
  // The prior around the global period only breaks near-ties: its width is the half-width of the
  // search range (in octaves), so a section at the range's edge, a change of tempo, keeps 61 % of
  // its evidence. (A width of 0.1 octave held a change from 120 to 150 BPM at 120.)
  const double width = 0.5 * std::log2(p.local_tempo_max / p.local_tempo_min);
  for (int64_t s = 0; s + win <= T; s += step) {
    auto lr = autocorrelation(nov, s, s + win,
                              static_cast<int>(std::min<double>(3 * period * p.local_tempo_lag_span + 2, win - 1)));
    knots.push_back({s + win / 2.0, pick_period(lr, period * p.local_tempo_min, period * p.local_tempo_max, period, width)});
  }
  // Median of three against single-window outliers.
  std::vector<std::pair<double, double>> med = knots;
  for (size_t i = 1; i + 1 < knots.size(); ++i) {
    double a[3] = {knots[i - 1].second, knots[i].second, knots[i + 1].second};
    std::sort(a, a + 3);
    med[i].second = a[1];
  }
  for (int64_t t = 0; t < T; ++t) {
    if (med.empty()) break;
    if (t <= med.front().first) local_period[t] = med.front().second;
    else if (t >= med.back().first) local_period[t] = med.back().second;
    else {
      size_t j = static_cast<size_t>((t - med.front().first) / step);
      j = std::min(j, med.size() - 2);
      while (j + 1 < med.size() && med[j + 1].first < t) ++j;
      const double w = (t - med[j].first) / (med[j + 1].first - med[j].first);
      local_period[t] = med[j].second * (1 - w) + med[j + 1].second * w;
    }
  }
  return local_period;
}

std::vector<int64_t> track_beat_frames(const std::vector<float>& nov, const std::vector<double>& local_period,
                                       double tightness);

// The pulse hierarchy's evidence for a beat period of L frames: the autocorrelation at 1, 2, 3
// and 4 x L, each taken as the mean over the 2p-1 lags around p x L (the comb filter of Davies &
// Plumbley 2007, whose widening teeth allow for the drift of longer periods). A beat period is
// also a period of the half-bar and bar levels, so the true level collects evidence at every
// multiple, where a 3:2 impostor (a syncopation's period) misses half of them. Multiples past the
// reach of `r` are left out and the rest rescaled, so short songs still compare like with like.
double comb_score(const std::vector<double>& r, double L) {
  double s = 0;
  int used = 0;
  for (int p = 1; p <= 4; ++p) {
    const long lo = std::lround(p * L - (p - 1)), hi = std::lround(p * L + (p - 1));
    if (lo < 1 || hi >= static_cast<long>(r.size())) break;
    double m = 0;
    for (long l = lo; l <= hi; ++l) m += r[l];
    s += m / double(hi - lo + 1);
    ++used;
  }
  return used ? s * 4.0 / used : 0.0;
}

double log_normal_prior(double L, double centre, double width_octaves) {
  const double oct = std::log2(L / centre) / width_octaves;
  return std::exp(-0.5 * oct * oct);
}

}  // namespace

// Significant at p < 0.01 (two-sided, the normal quantile 2.58), and deep: the snare's beats carry
// at least three times the accent of the beats between them, as a backbeat does where the high
// band holds little else on the beat (the hats sound between the beats, or not at all).
bool BackbeatAlternation::holds() const { return t >= 2.58 && depth >= 1.0; }

int choose_tempo_level(const std::vector<TempoLevel>& levels) {
  int best = -1;
  for (size_t k = 0; k < levels.size(); ++k)
    if (best < 0 || levels[k].score > levels[best].score) best = static_cast<int>(k);
  if (best < 0) return best;
  // The tempo stage's relatives lie within 4 % of their ratio, so 8 % covers two such estimates.
  auto related = [&](size_t k, int to, double ratio) { return std::abs(levels[k].period / levels[to].period * ratio - 1) < 0.08; };
  int faster = -1;
  for (size_t k = 0; k < levels.size(); ++k) {
    if (related(k, best, 1.5) && levels[k].comb > levels[best].comb && levels[k].objective > levels[best].objective &&
        (faster < 0 || levels[k].comb > levels[faster].comb))
      faster = static_cast<int>(k);
  }
  const int kept = faster >= 0 ? faster : best;
  for (size_t k = 0; k < levels.size(); ++k)
    if (related(k, kept, 0.5) && levels[k].backbeat.holds()) return static_cast<int>(k);
  return kept;
}

namespace {

// The backbeat test of a level: the high-band (snare and hat) accent at each beat the tracker
// found there, away from the song's first and last second as the objective's, split by parity.
BackbeatAlternation backbeat_alternation(const std::vector<float>& high_nov, const std::vector<int64_t>& beats, double fr,
                                         int64_t T) {
  double sum[2] = {}, sq[2] = {};
  int count[2] = {};
  const int64_t radius = std::max<int64_t>(1, std::lround(0.04 * fr));
  for (size_t i = 0; i < beats.size(); ++i) {
    if (beats[i] <= fr || beats[i] >= T - fr) continue;
    const double v = peak_near(high_nov, beats[i], radius);
    sum[i % 2] += v, sq[i % 2] += v * v, ++count[i % 2];
  }
  BackbeatAlternation a;
  if (count[0] < 3 || count[1] < 3) return a;
  double mean[2], var[2];
  for (int e = 0; e < 2; ++e) {
    mean[e] = sum[e] / count[e];
    var[e] = std::max(0.0, (sq[e] - count[e] * mean[e] * mean[e]) / (count[e] - 1));
  }
  const double diff = std::abs(mean[0] - mean[1]), se = std::sqrt(var[0] / count[0] + var[1] / count[1]);
  a.t = se > 0 ? diff / se : 0.0;
  a.depth = mean[0] + mean[1] > 0 ? diff / (0.5 * (mean[0] + mean[1])) : 0.0;
  return a;
}

// Beat interval (Sec. III-A, Assumption 2) over the metrical hierarchy: the best comb x prior
// period, then its octave and 3:2 relatives (x 1/2, 2/3, 3/2, 2), each at its own comb peak, are
// scored again by the comb, the prior and the beat tracker's own objective at that tempo (the
// mean novelty at the beats it finds, square-rooted: a second opinion on the same evidence), and
// the best is kept (choose_tempo_level). Where the level 3:2 faster beats it on the comb and on
// the objective both, the evidence decides, not the prior, which may only break near-ties. Only
// that way: a slower level's beats are a subset of a faster one's onsets wherever they nest, so
// both measures lean to slower levels by construction (the comb at a longer period takes in the
// bar's lags, and the tracker at a slow level picks the stronger beats and scores as high). A
// faster level wins the objective only where its added beats land on onsets too. Letting octave
// levels overrule the prior moved 11 of the 37 evaluation songs to half tempo, 9 of them wrongly;
// with slower 3:2 levels too, a song in four at 175 BPM went from half its tempo to a third.
// The one octave evidence that does not lean so is the drum pattern's (Goto 2001, "An audio-based
// real-time beat tracking system for music with or without drum-sounds": the snare on beats 2 and
// 4 marks the quarter-note level). A backbeat at the half tempo, its snare beats far above the
// others in the high band, says that level is the beat: at the half tempo of a song in four the
// snares fall between the beats, and alternate only in a half-time feel, which is heard at the
// half tempo too. The faster level's alternation says nothing, as a beat there alternates with its
// off-beat whichever level is the beat. Only the step to half tempo is taken (choose_tempo_level).
// Then the local period around it.
void tempo_stage(MusicContext& c) {
  const MusicParams& p = c.p;
  const double fr = c.mf.frame_rate;
  c.nov = beat_novelty(c.band_novelty, fr, p);
  c.low_nov = beat_novelty(c.curves.low_band, fr, p);
  c.high_nov = beat_novelty(c.curves.high_band, fr, p);
  for (std::vector<float>* read : {&c.band_novelty, &c.curves.low_band, &c.curves.high_band}) std::vector<float>().swap(*read);
  const double lo = 60.0 / p.tempo_max * fr, hi = 60.0 / p.tempo_min * fr;
  const double prior = 60.0 / p.tempo_prior * fr;
  const int max_lag = static_cast<int>(std::min<double>(4 * hi + 8, c.T - 1));
  auto r = autocorrelation(c.nov, 0, c.T, max_lag);
  if (r[0] > 0)
    for (double& v : r) v /= r[0];
  auto score_of = [&](double L) { return comb_score(r, L) * log_normal_prior(L, prior, p.tempo_prior_width); };
  const int first = std::max(2, static_cast<int>(std::floor(lo))), last = std::min(static_cast<int>(std::ceil(hi)), max_lag);
  double best = prior, best_value = -1;
  for (int L = first; L <= last; ++L)
    if (const double sc = score_of(L); sc > best_value) best_value = sc, best = L;
  std::vector<TempoLevel> candidates;
  for (double ratio : {1.0, 0.5, 2.0 / 3.0, 1.5, 2.0}) {
    const double target = best / ratio;
    // The relative's own comb peak within 4 % (tempo estimates of related levels are not exact).
    int at = -1;
    double comb_at = -1;
    for (int L = static_cast<int>(std::floor(target * 0.96)); L <= static_cast<int>(std::ceil(target * 1.04)); ++L) {
      if (L < first || L > last) continue;
      if (const double cs = comb_score(r, L); cs > comb_at) comb_at = cs, at = L;
    }
    if (at < 0 || comb_at <= 0) continue;
    const std::vector<double> steady(c.T, double(at));
    const auto beats = track_beat_frames(c.nov, steady, p.tightness);
    double sum = 0;
    int n = 0;
    for (int64_t b : beats)
      if (b > fr && b < c.T - fr) sum += c.nov[b], ++n;
    const double dp_mean = n ? sum / n : 0;
    candidates.push_back({double(at), score_of(at) * std::sqrt(std::max(0.0, dp_mean)), comb_at, dp_mean,
                          backbeat_alternation(c.high_nov, beats, fr, c.T)});
  }
  const int kept = choose_tempo_level(candidates);
  const int chosen = kept >= 0 ? static_cast<int>(candidates[kept].period) : static_cast<int>(best);
  // Sub-frame period from the comb x prior curve around the chosen lag.
  std::vector<double> curve(static_cast<size_t>(last) + 2, 0.0);
  for (int L = std::max(first, chosen - 1); L <= std::min(last, chosen + 1); ++L) curve[L] = score_of(L);
  c.period = (chosen > first && chosen < last) ? parabolic_peak(curve, chosen) : chosen;
  c.mf.tempo_bpm = 60.0 * fr / c.period;
  c.local_period = local_periods(c.nov, c.period, fr, p);
}

// Beat phase and refinement: each beat sits at a local maximum of the novelty near where the
// previous beat and the local period predict it, chosen jointly over the song by dynamic
// programming (the pulse-train cross-correlation of the paper, made to follow tempo drift).
std::vector<int64_t> track_beat_frames(const std::vector<float>& nov, const std::vector<double>& local_period,
                                       double tightness) {
  const int64_t T = static_cast<int64_t>(nov.size());
  std::vector<double> score(T);
  std::vector<int64_t> back(T, -1);
  // log(gap / P) = log(gap) - log(P), with log(gap) from a table: the inner loop takes no logarithm.
  std::vector<double> log_gap(1, 0.0);
  for (int64_t t = 0; t < T; ++t) {
    const double P = local_period[t];
    const double log_p = std::log(P);
    const int64_t from = t - static_cast<int64_t>(std::round(2.0 * P));
    const int64_t to = t - static_cast<int64_t>(std::round(0.5 * P));
    while (static_cast<int64_t>(log_gap.size()) <= t - std::max<int64_t>(0, from)) log_gap.push_back(std::log(double(log_gap.size())));
    double bv = 0;
    int64_t bi = -1;
    for (int64_t u = std::max<int64_t>(0, from); u <= to; ++u) {
      const double lr = log_gap[t - u] - log_p;
      const double v = score[u] - tightness * lr * lr;
      if (bi < 0 || v > bv) {
        bv = v;
        bi = u;
      }
    }
    score[t] = nov[t] + (bi >= 0 && bv > 0 ? bv : 0);
    back[t] = (bi >= 0 && bv > 0) ? bi : -1;
  }
  // The last beat: the best-scoring local maximum within the last period.
  int64_t end = -1;
  const int64_t from = std::max<int64_t>(1, T - 1 - static_cast<int64_t>(std::round(local_period[T - 1])));
  for (int64_t t = from; t < T - 1; ++t)
    if (score[t] >= score[t - 1] && score[t] >= score[t + 1] && (end < 0 || score[t] > score[end])) end = t;
  if (end < 0) end = T - 1;
  std::vector<int64_t> beat_frames;
  for (int64_t t = end; t >= 0; t = back[t]) beat_frames.push_back(t);
  std::reverse(beat_frames.begin(), beat_frames.end());
  return beat_frames;
}

// Beats in leading and trailing silence: those whose novelty neighbourhood is far below the
// typical beat's.
void trim_silent_beats(std::vector<int64_t>& beat_frames, const std::vector<float>& nov) {
  if (beat_frames.empty()) return;
  std::vector<float> s;
  for (auto f : beat_frames) s.push_back(peak_near(nov, f, 3));
  std::vector<float> sorted = s;
  std::sort(sorted.begin(), sorted.end());
  const float thr = 0.1f * sorted[sorted.size() / 2];
  size_t a = 0, b = beat_frames.size();
  while (a < b && s[a] < thr) ++a;
  while (b > a && s[b - 1] < thr) --b;
  beat_frames = std::vector<int64_t>(beat_frames.begin() + a, beat_frames.begin() + b);
}

// The strips the beats open: from the frame centred on each beat to the next beat's (the last
// one as long as the strip before it), at least one frame, within the song.
StripSums beat_strips(const MusicContext& c, const std::vector<double>& beats, bool chord) {
  const int64_t T = c.T;
  auto frame_of = [&](double time) { return strip_frame(time, c.p, T); };
  std::vector<int64_t> begin(beats.size()), end(beats.size());
  for (size_t b = 0; b < beats.size(); ++b) {
    const int64_t f0 = frame_of(beats[b]);
    const int64_t f1 = b + 1 < beats.size() ? frame_of(beats[b + 1]) : std::min<int64_t>(T, f0 + (b > 0 ? f0 - frame_of(beats[b - 1]) : 1));
    begin[b] = f0;
    end[b] = std::min(std::max(f1, f0 + 1), T);
  }
  const int chord_hi = std::min(c.F - 2, int(std::floor(c.p.chord_max_hz / c.bin_hz)));
  return StripSums(std::move(begin), std::move(end), chord ? chord_hi : 0);
}

// Fills each set's sums: from the frames' chroma and chord peaks where the song held them, else in
// a second pass over the song (the same additions in the same order).
void strip_sums(const MusicContext& c, std::vector<StripSums*> sets) {
  const FrameCurves& fc = c.curves;
  auto add = [&](const SyncFrame& f) {
    for (StripSums* s : sets) s->add(f);
  };
  if (!fc.chroma.empty()) {
    for (int64_t t = 0; t < c.T; ++t) {
      const uint32_t i = fc.chord_peak_start[t];
      add(SyncFrame{t, &fc.chroma[t], &fc.timbre[t], fc.chord_peak_bin.data() + i, fc.chord_peak_power.data() + i, fc.chord_peak_start[t + 1] - i});
    }
    return;
  }
  if (std::all_of(sets.begin(), sets.end(), [](const StripSums* s) { return s->size() == 0; })) return;  // no beats to sum over
  SpectralBlocks second(c.p, c.backend, c.samples, c.peak, false, add);
  c.feed(second);
  second.finish();
}

// Harmonic change at each beat: one minus the cosine between the chroma (pitch classes of the
// log-compressed power between chroma-min and chroma-max Hz) of the strip the beat opens and of
// the strip before it. Chords change on beats rather than between them, and at bar lines more
// than inside bars. The strips' chroma, each scaled to unit length:
std::vector<std::array<double, 12>> beat_chromas(const StripSums& strips) {
  std::vector<std::array<double, 12>> chroma = strips.chroma;
  for (std::array<double, 12>& v : chroma) {
    double norm = 0;
    for (double x : v) norm += x * x;
    norm = std::sqrt(norm) + 1e-12;
    for (double& x : v) x /= norm;
  }
  return chroma;
}

// Harmonic change across windows of `w` beats: one minus the cosine between the summed chroma of
// the w beats before beat i and of the w beats it opens (fewer at the song's ends). One beat (w 1)
// sees every chord change; two beats see the chords that hold for half a bar and more, and average
// out the passing notes and the walking bass that change on every beat.
std::vector<double> windowed_chroma_changes(const std::vector<std::array<double, 12>>& chroma, size_t w) {
  const size_t n = chroma.size();
  std::vector<double> change(n, 0.0);
  auto sum = [&](size_t a, size_t b) {
    std::array<double, 12> v{};
    for (size_t i = a; i < b; ++i)
      for (int q = 0; q < 12; ++q) v[q] += chroma[i][q];
    return v;
  };
  for (size_t i = 1; i < n; ++i) {
    const std::array<double, 12> before = sum(i >= w ? i - w : 0, i), after = sum(i, std::min(n, i + w));
    double dot = 0, nb = 0, na = 0;
    for (int q = 0; q < 12; ++q) dot += before[q] * after[q], nb += before[q] * before[q], na += after[q] * after[q];
    change[i] = nb > 0 && na > 0 ? 1 - dot / std::sqrt(nb * na) : 0.0;
  }
  if (n > 1) change[0] = change[1];
  return change;
}

// Timbre change across windows of `w` beats: the distance between the mean spectral envelope of
// the w beats before beat i and of the w beats it opens, each band standardised over the song
// (Foote's novelty, 2000, on beat-synchronous log band energies; the timbre feature of Durand et
// al.'s downbeat tracking, 2017). Instruments enter and leave, and the bass changes register, at
// bar lines; a song's texture, unlike its chords, also changes where it repeats one chord for
// bars. 0 where a window would leave the song.
std::vector<double> windowed_timbre_changes(const StripSums& strips, size_t w) {
  const size_t n = strips.size();
  std::vector<std::array<double, kTimbreBands>> z(n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < kTimbreBands; ++k) z[i][k] = strips.timbre[i][k] / double(std::max<int64_t>(1, strips.frames(i)));
  for (int k = 0; k < kTimbreBands; ++k) {
    double mean = 0, ss = 0;
    for (size_t i = 0; i < n; ++i) mean += z[i][k] / n;
    for (size_t i = 0; i < n; ++i) ss += (z[i][k] - mean) * (z[i][k] - mean);
    const double sd = std::sqrt(ss / std::max<size_t>(1, n));
    for (size_t i = 0; i < n; ++i) z[i][k] = sd > 0 ? (z[i][k] - mean) / sd : 0.0;
  }
  std::vector<double> change(n, 0.0);
  for (size_t i = w; i + w <= n; ++i) {
    double d2 = 0;
    for (int k = 0; k < kTimbreBands; ++k) {
      double before = 0, after = 0;
      for (size_t j = 0; j < w; ++j) before += z[i - w + j][k], after += z[i + j][k];
      d2 += (before - after) * (before - after) / double(w * w);
    }
    change[i] = std::sqrt(d2);
  }
  return change;
}

// The mean over beats [a, b) of `x`'s peak near each beat + phase x its inter-beat interval,
// within a 24th of the interval (a sub-beat position, tempo drift allowed for).
double beat_profile(const std::vector<float>& x, const std::vector<int64_t>& beats, double phase, size_t a = 0,
                    size_t b = SIZE_MAX) {
  double s = 0;
  int n = 0;
  for (size_t i = a; i + 1 < std::min(b, beats.size()); ++i) {
    const double P = double(beats[i + 1] - beats[i]);
    s += peak_near(x, beats[i] + std::lround(phase * P), std::max<int64_t>(1, std::lround(P / 24)));
    ++n;
  }
  return n ? s / n : 0.0;
}

// The tracker finds the right period but may ride an off-beat, which repeats at the same period.
// Two metrical facts tell it. A swung beat divides long-short (two thirds, then one): a strong
// onset a third of a beat after the tracked one, where two thirds after there is little, means
// the tracked pulse is the swung eighth, and the beat is that later onset. With straight
// subdivisions the beat and the off-beat half a period away are told apart by the kick and bass
// (the low band), the full novelty and the harmony (chords change on beats): the beat is the
// phase that holds the larger share of the three together (each share: the phase's value over
// the sum at both phases).
struct PhaseEvidence {
  std::vector<double> shift;  // per tracked beat, what the novelty alone decides: 0, or a third where the beat swings
  bool straight = false;      // else the beat against its off-beat half a period away, harmony included
  double novelty_share = 0;   // the off-beat's share of the full novelty plus its share of the low band's
};

// Whether the tracked beats [a, b) ride a swung eighth (above).
bool rides_swung_eighth(const std::vector<int64_t>& beats, const MusicContext& c, size_t a, size_t b) {
  const double on = beat_profile(c.nov, beats, 0, a, b), third = beat_profile(c.nov, beats, 1.0 / 3, a, b);
  const double two_thirds = beat_profile(c.nov, beats, 2.0 / 3, a, b);
  return on > 0 && third >= c.p.swing_share * on && third >= 2 * two_thirds;
}

// Where a song rides a swung eighth, the beats either side of a beat whose sub-beat onsets decide
// whether that beat does: the tracker can ride the beat through an intro in straight time and slip
// to the swung eighth where the swing starts, and only the beats it rode off the beat move. Eight
// (two bars of four) either side: with four, two MIDI renders' beats moved back and forth in places
// (boogi_marabi, slow_neasy: beat F 0.92-0.95 against 0.95-0.98).
constexpr size_t kSwingWindowBeats = 8;

PhaseEvidence phase_evidence(const std::vector<int64_t>& beats, const MusicContext& c) {
  PhaseEvidence e;
  e.shift.assign(beats.size(), 0.0);
  if (beats.size() < 4) return e;
  const double on = beat_profile(c.nov, beats, 0), half = beat_profile(c.nov, beats, 0.5);
  const double low_on = beat_profile(c.low_nov, beats, 0), low_half = beat_profile(c.low_nov, beats, 0.5);
  if (rides_swung_eighth(beats, c, 0, beats.size())) {
    // Only whole windows decide: the beats nearer the song's ends than a window's half take the
    // decision of the nearest whole one (an end fades, and a reverb tail holds no sub-beats).
    // A song shorter than one window keeps the whole song's decision.
    const size_t w = kSwingWindowBeats, n = beats.size();
    if (n < 2 * w + 1) e.shift.assign(n, 1.0 / 3);
    else
      for (size_t i = 0; i < n; ++i) {
        const size_t centre = std::clamp(i, w, n - 1 - w);
        if (rides_swung_eighth(beats, c, centre - w, centre + w + 1)) e.shift[i] = 1.0 / 3;
      }
  } else if (on + half > 0 && low_on + low_half > 0) {
    e.straight = true;
    e.novelty_share = half / (on + half) + low_half / (low_on + low_half);
  }
  return e;
}

// The tracked beats each moved later by its `shift` of a period, onto the novelty's peak nearby.
std::vector<int64_t> shift_beats(const std::vector<int64_t>& beats, const std::vector<double>& shift, const MusicContext& c) {
  if (std::all_of(shift.begin(), shift.end(), [](double s) { return s == 0; })) return beats;
  const int64_t T = c.T;
  std::vector<int64_t> moved;
  // The beat before the first tracked one, where the pulse moves later from the start.
  const double P0 = double(beats[1] - beats[0]);
  if (shift[0] > 0 && beats[0] - std::lround((1 - shift[0]) * P0) >= 0) moved.push_back(beats[0] - std::lround((1 - shift[0]) * P0));
  for (size_t i = 0; i < beats.size(); ++i) {
    const double P = double(i + 1 < beats.size() ? beats[i + 1] - beats[i] : beats[i] - beats[i - 1]);
    moved.push_back(beats[i] + std::lround(shift[i] * P));
  }
  // Each moved beat onto the novelty's peak within a twelfth of a beat; where the shift ends, a
  // beat less than half a beat after the one before is the same beat.
  std::vector<int64_t> out;
  for (size_t i = 0; i < moved.size(); ++i) {
    const double P = double(i + 1 < moved.size() ? moved[i + 1] - moved[i] : moved[i] - moved[i - 1]);
    const int64_t w = std::max<int64_t>(1, std::lround(P / 12));
    int64_t at = moved[i];
    float m = -1;
    for (int64_t u = std::max<int64_t>(0, moved[i] - w); u <= std::min(T - 1, moved[i] + w); ++u)
      if (c.nov[u] > m) m = c.nov[u], at = u;
    if (moved[i] < T && (out.empty() || double(at - out.back()) >= 0.5 * P)) out.push_back(at);
  }
  return out;
}

// Simple or compound: a beat divided in three carries onsets at both its thirds, alike (each at
// least half the other: a swung beat, long-short, sounds only the later third), above the
// subdivision floor (a share of the beat's own onset: less is the beat's decay), and more than
// twice what sounds at its half.
int beat_subdivision(const std::vector<int64_t>& beats, const std::vector<float>& nov, double floor_share) {
  const double on = beat_profile(nov, beats, 0), half = beat_profile(nov, beats, 0.5);
  const double third = beat_profile(nov, beats, 1.0 / 3), two_thirds = beat_profile(nov, beats, 2.0 / 3);
  const double weaker = std::min(third, two_thirds), stronger = std::max(third, two_thirds);
  return on > 0 && weaker >= 0.5 * stronger && weaker >= floor_share * on && weaker > 2 * half ? 3 : 2;
}

// A phase's beats as the song reports them: trimmed of the silent ends, their subdivision, and
// their times at the novelty's sub-frame peaks.
struct BeatPhase {
  std::vector<int64_t> frames;
  std::vector<double> times;
  int subdivision = 2;
};

BeatPhase finish_beats(std::vector<int64_t> frames, const MusicContext& c) {
  BeatPhase b;
  trim_silent_beats(frames, c.nov);
  b.subdivision = beat_subdivision(frames, c.nov, c.p.subdivision_floor);
  for (auto f : frames) {
    const double ft = parabolic_peak(c.nov, static_cast<int>(f));
    const double t = onset_frame_time(ft, c.p);
    if (t >= 0 && t <= c.mf.duration) b.times.push_back(t);
  }
  b.frames = std::move(frames);
  return b;
}

// Beats, their phase checked against the off-beat (the harmony's part of that test reads the
// strips at the beats and half-way between them), and the strips the final beats open. Both
// phases' beats are found before the harmony is read, so that one pass over the frames' chroma
// and chord peaks (held, or a second decode of a long song) serves the test and the bars alike.
void beats_stage(MusicContext& c) {
  const std::vector<int64_t> tracked = track_beat_frames(c.nov, c.local_period, c.p.tightness);
  const PhaseEvidence e = phase_evidence(tracked, c);
  BeatPhase on = finish_beats(shift_beats(tracked, e.shift, c), c), off;
  std::vector<double> at_beat, at_half;
  std::vector<int64_t> halves;  // the frames half-way between the tracked beats
  if (e.straight) {
    off = finish_beats(shift_beats(tracked, std::vector<double>(tracked.size(), 0.5), c), c);
    for (size_t i = 0; i + 1 < tracked.size(); ++i) {
      at_beat.push_back(onset_frame_time(double(tracked[i]), c.p));
      at_half.push_back(onset_frame_time(0.5 * double(tracked[i] + tracked[i + 1]), c.p));
      halves.push_back((tracked[i] + tracked[i + 1]) / 2);
    }
  }
  // The bars need two beats at least; fewer sum nothing.
  auto bar_strips = [&](const BeatPhase& b) { return b.times.size() >= 2 ? beat_strips(c, b.times, true) : StripSums(); };
  StripSums beat_sums = beat_strips(c, at_beat, false), half_sums = beat_strips(c, at_half, false);
  StripSums on_sums = bar_strips(on), off_sums = bar_strips(off);
  strip_sums(c, {&beat_sums, &half_sums, &on_sums, &off_sums});
  bool shifted = false;
  if (e.straight) {
    double harm_on = 0, harm_half = 0;
    for (double v : windowed_chroma_changes(beat_chromas(beat_sums), 1)) harm_on += v;
    for (double v : windowed_chroma_changes(beat_chromas(half_sums), 1)) harm_half += v;
    const double share = e.novelty_share + (harm_on + harm_half > 0 ? harm_half / (harm_on + harm_half) : 0.5);
    // A backbeat sounds on the beat (tempo_stage): beats that carry one, between off-beats that
    // do not, stay where they are.
    const double fr = c.mf.frame_rate;
    const bool backbeat_on = backbeat_alternation(c.high_nov, tracked, fr, c.T).holds() &&
                             !backbeat_alternation(c.high_nov, halves, fr, c.T).holds();
    shifted = share > 1.5 && !backbeat_on;
  }
  BeatPhase& chosen = shifted ? off : on;
  c.beat_frames = std::move(chosen.frames);
  c.mf.subdivision = chosen.subdivision;
  c.mf.beats = std::move(chosen.times);
  c.strips = std::move(shifted ? off_sums : on_sums);
  if (c.mf.beats.size() < 2) c.mf.warnings.push_back(c.name + ": no steady beat found");
}

// Chord change at each beat (Eq. 5-6): histogram of spectral peaks below chord-max-hz over each
// inter-beat strip, its peaks P_peak, and the summed positive change P_diff.
std::vector<double> chord_changes(const StripSums& strips) {
  const size_t n = strips.size();
  std::vector<std::vector<double>> ppeak(n);
  for (size_t b = 0; b < n; ++b) {
    const std::vector<double>& hist = strips.chord_hist[b];
    ppeak[b].assign(hist.size() - 1, 0.0);
    const double total = std::accumulate(hist.begin(), hist.end(), 0.0);
    if (total <= 0) continue;
    for (size_t k = 1; k + 1 < hist.size(); ++k)
      if (hist[k] >= hist[k - 1] && hist[k] >= hist[k + 1]) ppeak[b][k] = hist[k] / total;
  }
  std::vector<double> change(n, 0.0);
  for (size_t b = 1; b < n; ++b) {
    double s = 0;
    for (size_t k = 0; k < ppeak[b].size(); ++k) s += std::max(0.0, ppeak[b][k] - ppeak[b - 1][k]);
    change[b] = s;
  }
  if (n > 1) change[0] = change[1];
  return change;
}

struct Spread {
  double mean = 0, sd = 0;
};

// The mean and standard deviation of `v` over [edge, size - edge).
Spread spread_inside(const std::vector<double>& v, size_t edge) {
  const size_t a = std::min(edge, v.size()), b = std::max(a, v.size() - a);
  Spread s;
  for (size_t i = a; i < b; ++i) s.mean += v[i];
  s.mean /= std::max<size_t>(1, b - a);
  for (size_t i = a; i < b; ++i) s.sd += (v[i] - s.mean) * (v[i] - s.mean);
  s.sd = std::sqrt(s.sd / std::max<size_t>(1, b - a));
  return s;
}

// `v` less its mean over `unit` (its standard deviation where none is given), both over
// [edge, size - edge); the `edge` values at either end are 0 (no evidence either way).
std::vector<double> standardised(const std::vector<double>& v, size_t edge = 0, double unit = -1) {
  const Spread s = spread_inside(v, edge);
  if (unit < 0) unit = s.sd;
  std::vector<double> z(v.size(), 0.0);
  if (unit > 0)
    for (size_t i = std::min(edge, v.size()); i + edge < v.size(); ++i) z[i] = (v[i] - s.mean) / unit;
  return z;
}

// Bar-length repetition: rhythm and harmony repeat from bar to bar, so beats one bar apart sound
// more alike than beats at another lag (the beat-synchronous self-similarity of Gainza 2009,
// "Automatic musical meter detection"; Foote's similarity matrix). Each beat is described by its
// chroma and by its onset pattern (the full and the kick-and-bass novelty at the beat's 0, 1/4,
// 1/3, 1/2, 2/3 and 3/4), each a unit vector; two beats' similarity is the mean of the two
// cosines. Per beat: the similarity to the beats 4 and 8 away (bars of four, two of them) less
// that to the beats 3 and 6 away (bars of three), over the neighbours on either side, scaled to
// unit RMS over the song (its mean kept: that is the song's metre).
std::vector<double> bar_repetition(const MusicContext& c, const std::vector<double>& beats,
                                   const std::vector<std::array<double, 12>>& chroma) {
  const size_t n = beats.size();
  std::vector<double> d(n, 0.0);
  if (n < 10) return d;
  constexpr int kPhases = 6;
  const double phases[kPhases] = {0, 0.25, 1.0 / 3, 0.5, 2.0 / 3, 0.75};
  std::vector<std::array<double, 2 * kPhases>> rhythm(n);
  auto frame_of = [&](double t) { return onset_frame_at(c, t); };
  for (size_t i = 0; i < n; ++i) {
    const int64_t f = frame_of(beats[i]);
    const double P = double(i + 1 < n ? frame_of(beats[i + 1]) - f : f - frame_of(beats[i - 1]));
    const int64_t w = std::max<int64_t>(1, std::lround(P / 24));
    double norm = 0;
    for (int k = 0; k < kPhases; ++k) {
      const int64_t at = f + std::lround(phases[k] * P);
      rhythm[i][k] = peak_near(c.nov, at, w);
      rhythm[i][kPhases + k] = peak_near(c.low_nov, at, w);
    }
    for (double x : rhythm[i]) norm += x * x;
    norm = std::sqrt(norm) + 1e-12;
    for (double& x : rhythm[i]) x /= norm;
  }
  auto sim = [&](size_t a, size_t b) {
    double hc = 0, hr = 0;
    for (int q = 0; q < 12; ++q) hc += chroma[a][q] * chroma[b][q];
    for (int k = 0; k < 2 * kPhases; ++k) hr += rhythm[a][k] * rhythm[b][k];
    return 0.5 * (hc + hr);
  };
  // Mean similarity at lag L over both sides of beat i (one side at the song's ends).
  auto at_lag = [&](size_t i, size_t L) {
    double s = 0;
    int k = 0;
    if (i >= L) s += sim(i, i - L), ++k;
    if (i + L < n) s += sim(i, i + L), ++k;
    return k ? s / k : 0.0;
  };
  double ss = 0;
  for (size_t i = 0; i < n; ++i) {
    d[i] = at_lag(i, 4) + at_lag(i, 8) - at_lag(i, 3) - at_lag(i, 6);
    ss += d[i] * d[i];
  }
  const double rms = std::sqrt(ss / n);
  for (double& x : d) x = rms > 0 ? x / rms : 0.0;
  return d;
}

// A metre's accent template over its bar: the metrical grid of Lerdahl & Jackendoff (1983), one
// dot per level a position starts (3/4: 2 1 1; 4/4: 3 1 2 1), centred and scaled to unit RMS per
// beat so that metres of different lengths score on one scale.
std::vector<double> accent_template(int meter) {
  std::vector<double> g = meter == 3 ? std::vector<double>{2, 1, 1} : std::vector<double>{3, 1, 2, 1};
  double mean = 0, ss = 0;
  for (double x : g) mean += x / g.size();
  for (double& x : g) x -= mean, ss += x * x;
  for (double& x : g) x *= std::sqrt(g.size() / ss);
  return g;
}

// The backbeat's template, scored against the snare-and-hat accent negated: popular music in four
// sounds its snare on beats 2 and 4 (the backbeat), a waltz its chords on 2 and 3 (oom-pah-pah).
// Unit RMS per beat, as above. (The kick on 1 and 3 was tried as well, as kick less snare: in the
// MIDI renders the bass sounds on every beat in the kick's band, and both sets scored lower.)
std::vector<double> backbeat_template(int meter) {
  return meter == 3 ? std::vector<double>{std::sqrt(2.0), -std::sqrt(0.5), -std::sqrt(0.5)} : std::vector<double>{1, -1, 1, -1};
}

// The half-bar change's template: where a chord holds for a bar, the change between the two beats
// before a beat and the two it opens is whole at the bar line, half at the beats beside it (one of
// the two windows straddles the line) and none at the half bar of a bar of four, where both
// windows lie inside the bar (1 1/2 0 1/2 in four, 1 1/2 1/2 in three). This is what tells beat 1
// from beat 3, which the backbeat and the one-beat change score alike. Centred, unit RMS per beat.
std::vector<double> half_bar_template(int meter) {
  return meter == 3 ? std::vector<double>{std::sqrt(2.0), -std::sqrt(0.5), -std::sqrt(0.5)}
                    : std::vector<double>{std::sqrt(2.0), 0, -std::sqrt(2.0), 0};
}

// Per-beat evidence for the bar decoder: each cue is scored against its template of the metre.
struct BarCues {
  std::vector<double> harmonic;        // chord and chroma change (accent_template)
  std::vector<double> half_bar;        // chroma change across two-beat windows (half_bar_template)
  std::vector<double> timbre;          // spectral-envelope change across two-beat windows (half_bar_template)
  std::vector<double> backbeat;        // the snare-and-hat accent, negated (backbeat_template)
  std::vector<double> four_over_three; // bar-length repetition: for bars of four, against bars of three
};

// Each beat's evidence for a state (metre 3 or 4, position in the bar): every cue against its
// template at that position, and half the bar-repetition evidence for bars of four, half against
// bars of three.
class BarEvidence {
 public:
  explicit BarEvidence(const BarCues& cues) : cues_(cues) {
    for (int m : {3, 4}) accent_[m] = accent_template(m), backbeat_[m] = backbeat_template(m), half_bar_[m] = half_bar_template(m);
  }
  size_t size() const { return cues_.harmonic.size(); }
  double gain(int m, int k, size_t i) const {
    return accent_[m][k] * cues_.harmonic[i] + half_bar_[m][k] * (cues_.half_bar[i] + cues_.timbre[i]) + backbeat_[m][k] * cues_.backbeat[i] +
           (m == 4 ? 0.5 : -0.5) * cues_.four_over_three[i];
  }

 private:
  const BarCues& cues_;
  std::vector<double> accent_[5], backbeat_[5], half_bar_[5];
};

struct BarPath {
  std::vector<int> meter, position;  // per beat; position 0 is the downbeat
};

// Bar phase and metre over the song by dynamic programming (a Viterbi decoding over the states
// (metre, position in bar)): each beat's bar-line evidence is scored against the metre's accent
// template, positions advance one per beat, and a bar may be followed by one of another metre at
// meter-change-cost, so a change inside a song is followed rather than averaged. `even_only` leaves
// out the bars of three.
BarPath decode_bars(const BarEvidence& evidence, double change_cost, bool even_only) {
  const int meters[] = {3, 4};
  std::vector<std::pair<int, int>> states;  // (meter, position)
  for (int m : meters)
    for (int k = 0; k < m; ++k) states.push_back({m, k});
  const int S = static_cast<int>(states.size());
  auto index = [&](int m, int k) { return (m == 3 ? 0 : 3) + k; };
  const size_t n = evidence.size();
  std::vector<double> score(S), next(S);
  std::vector<int> back(n * S, -1);
  for (int j = 0; j < S; ++j) score[j] = even_only && states[j].first == 3 ? -1e300 : evidence.gain(states[j].first, states[j].second, 0);
  for (size_t i = 1; i < n; ++i) {
    for (int j = 0; j < S; ++j) {
      const auto [m, k] = states[j];
      int from = -1;
      double best = -1e300;
      if (k > 0) {
        from = index(m, k - 1);
        best = score[from];
      } else {
        for (int mm : meters) {
          const double v = score[index(mm, mm - 1)] - (mm == m ? 0.0 : change_cost);
          if (v > best) best = v, from = index(mm, mm - 1);
        }
      }
      next[j] = even_only && m == 3 ? -1e300 : best + evidence.gain(m, k, i);
      back[i * S + j] = from;
    }
    std::swap(score, next);
  }
  int j = static_cast<int>(std::max_element(score.begin(), score.end()) - score.begin());
  BarPath path;
  path.meter.resize(n);
  path.position.resize(n);
  for (size_t i = n; i-- > 0;) {
    path.meter[i] = states[j].first;
    path.position[i] = states[j].second;
    if (i > 0) j = back[i * S + j];
  }
  return path;
}

// Whether, over the beats [a, b) decoded in bars of four, `v` at the third beats rises from its
// level at the even beats at least three quarters of the way to its level at the first beats. The
// 3 1 2 1 template puts a four-beat bar's half-bar half way, two bars of two all the way; three
// quarters is the boundary between the two.
bool third_opens_a_bar(const BarPath& path, const std::vector<double>& v, size_t a, size_t b) {
  double sum[4] = {}, count[4] = {};
  for (size_t i = a; i < b; ++i) sum[path.position[i]] += v[i], ++count[path.position[i]];
  if (count[0] < 2 || count[2] < 2 || count[1] + count[3] < 2) return false;
  const double first = sum[0] / count[0], third = sum[2] / count[2], even = (sum[1] + sum[3]) / (count[1] + count[3]);
  return first > even && third - even >= 0.75 * (first - even);
}

// Confidence in the bar phase: how far the chosen path's evidence leads the runner-up phase's, in
// units of its standard error. The runner-up is the best of the decoded path shifted by one, two
// or three beats, each bar's metre kept (in bars of two, a shift of two moves no downbeat and is
// no alternative there). Per beat, d is the evidence for the chosen state less that for the
// shifted one; z = mean(d) / (sd(d) / sqrt(n)) is the paired t statistic of the lead, and the
// confidence erf(z / sqrt 2) is one less the two-sided p-value of a lead that large by chance (a
// normal approximation): 0 where no cue tells the phases apart, near 1 several standard errors up.
// (The margin of the decoder's end states, used before, read only the song's last bars, since a
// path may shift its phase through a change of metre, and it was 0 wherever bars of three were
// ruled out: on the evaluation songs it ranked wrong bars above right ones.)
double phase_confidence(const BarEvidence& evidence, const BarPath& decoded, const std::vector<int>& final_meter) {
  const size_t n = decoded.meter.size();
  if (n < 2) return 0;
  // Beat i's lead over the path shifted by `shift` beats; nullopt where the shift moves no downbeat.
  auto lead = [&](int shift, size_t i) -> std::optional<double> {
    const int m = decoded.meter[i], k = decoded.position[i], shifted = (k + shift) % m;
    if (final_meter[i] == 2 ? shifted % 2 == k % 2 : shifted == k) return std::nullopt;
    return evidence.gain(m, k, i) - evidence.gain(m, shifted, i);
  };
  int runner_up = 0;
  double total = 0;
  for (int shift = 1; shift <= 3; ++shift) {
    double sum = 0;
    bool moves = false;
    for (size_t i = 0; i < n; ++i)
      if (const std::optional<double> d = lead(shift, i)) sum += *d, moves = true;
    if (moves && (runner_up == 0 || sum < total)) runner_up = shift, total = sum;
  }
  if (runner_up == 0 || total <= 0) return 0;
  const double mean = total / n;
  double ss = 0;
  for (size_t i = 0; i < n; ++i) {
    const double d = lead(runner_up, i).value_or(0.0);
    ss += (d - mean) * (d - mean);
  }
  const double sd = std::sqrt(ss / (n - 1));
  if (sd <= 0) return 1;
  return std::erf(mean / (sd / std::sqrt(double(n))) / std::sqrt(2.0));
}

// Bar structure (Assumption 3): the bar lines are where the harmony changes. The decoder above
// finds the metre (3 or 4) and phase from five cues per beat: the harmonic evidence (its chord
// change, Eq. 5-6, plus its chroma change, each standardised over the song), the half-bar change
// (the chroma change across two-beat windows, which tells beat 1 from beat 3), the timbre change
// across the same windows (instruments and registers change at bar lines too), the backbeat
// (snare and hats on the weak beats) and bar-length repetition (bars of four against three).
// (The kick-and-bass onset strength at the beat was tried as an accent of the strong beats and
// lowered the downbeat F of both evaluation sets: kicks fall on beats 1 and 3 alike, and on every
// beat in dance music; the low band serves the beat phase and the bars of two instead.) A bar of
// four whose third beat carries as much evidence as its first is two bars of two (2/4, or 6/8
// where the beat divides in three), in harmony, kick and timbre alike: nothing then says the bar
// spans four beats.
void bars_stage(MusicContext& c) {
  MusicFeatures& mf = c.mf;
  mf.chord_change = chord_changes(c.strips);
  const size_t n = mf.beats.size();
  const std::vector<std::array<double, 12>> chromas = beat_chromas(c.strips);
  const std::vector<double> one_beat = windowed_chroma_changes(chromas, 1);
  const std::vector<double> chord = standardised(mf.chord_change), chroma = standardised(one_beat);
  BarCues cues;
  std::vector<double>& evidence = cues.harmonic;
  evidence.resize(n);
  for (size_t i = 0; i < n; ++i) evidence[i] = chord[i] + chroma[i];
  evidence[0] = 0;  // the first beat has no strip before it to change from: no evidence either way
  // The kick-and-bass accent at each beat (for bars of two, below), and the snare-and-hat accent:
  // the backbeat cue is its negative, as the snare and hats sound on the weak beats.
  std::vector<double> accent(n), high_accent(n);
  for (size_t i = 0; i < n; ++i) {
    const int64_t f = onset_frame_at(c, mf.beats[i]);
    accent[i] = peak_near(c.low_nov, f, std::lround(0.04 * mf.frame_rate));
    high_accent[i] = peak_near(c.high_nov, f, std::lround(0.04 * mf.frame_rate));
  }
  // The half-bar change in the one-beat change's unit (the same measure, over wider windows): a
  // song whose harmony never changes has only noise in both, and the average over two strips
  // must not make that noise count for more. It is evidence only where both windows hold two whole
  // strips: not at the first two beats, nor at the last two, whose windows take in the last beat's
  // strip (it runs a period past the last beat, into what may be the song's end).
  cues.half_bar = standardised(windowed_chroma_changes(chromas, 2), 2, spread_inside(one_beat, 0).sd);
  for (double& x : cues.half_bar) x *= c.p.half_bar_weight;
  // The timbre change over the same windows, standardised on its own (its unit is not the chroma's),
  // evidence at the same beats.
  const std::vector<double> timbre_change = standardised(windowed_timbre_changes(c.strips, 2), 2);
  cues.timbre = timbre_change;
  for (double& x : cues.timbre) x *= c.p.timbre_bar_weight;
  cues.backbeat = standardised(high_accent);
  for (double& x : cues.backbeat) x *= -c.p.backbeat_weight;
  cues.four_over_three = bar_repetition(c, mf.beats, chromas);
  for (double& x : cues.four_over_three) x *= c.p.bar_repetition_weight;
  // A backbeat (tempo_stage) alternates by the beat's parity over the whole song, which a bar of
  // three cannot keep: its parity turns every bar. So the bars are even.
  const bool backbeat = backbeat_alternation(c.high_nov, c.beat_frames, mf.frame_rate, c.T).holds();
  // The last beat is no evidence either way in any cue: its strip runs a period past it, into what
  // may be the song's end, and its repetition and accent see one side only. (Read there, the
  // song's end alone could close the last bar early.)
  if (n > 1)
    for (std::vector<double>* cue : {&cues.harmonic, &cues.half_bar, &cues.timbre, &cues.backbeat, &cues.four_over_three})
      cue->back() = 0;
  const BarEvidence bar_evidence(cues);
  BarPath path = decode_bars(bar_evidence, c.p.meter_change_cost, backbeat);
  const BarPath decoded = path;
  // Runs of metre 4 whose third beats open a bar as the first do, in harmonic change and in the
  // kick-and-bass accent alike, are bars of two.
  for (size_t a = 0; a < n;) {
    size_t b = a;
    while (b < n && path.meter[b] == path.meter[a]) ++b;
    if (path.meter[a] == 4) {
      if (third_opens_a_bar(path, evidence, a, b) && third_opens_a_bar(path, accent, a, b) &&
          third_opens_a_bar(path, timbre_change, a, b))
        for (size_t i = a; i < b; ++i) path.meter[i] = 2, path.position[i] %= 2;
    }
    a = b;
  }
  std::vector<int> count(5, 0);
  for (int m : path.meter) ++count[m];
  mf.meter = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
  mf.downbeat_confidence = phase_confidence(bar_evidence, decoded, path.meter);
  mf.beat_in_bar.resize(n);
  for (size_t i = 0; i < n; ++i) {
    mf.beat_in_bar[i] = path.position[i] + 1;
    if (path.position[i] == 0) mf.downbeats.push_back(mf.beats[i]);
  }
  double mean = 0;
  for (double v : mf.chord_change) mean += v / n;
  mf.asc_beat.resize(n);
  const double m = mean > 0 ? mean : 1;
  const double floor = c.p.beat_floor;
  for (size_t i = 0; i < n; ++i) mf.asc_beat[i] = std::min(4.0, floor + (1 - floor) * mf.chord_change[i] / m);
}

}  // namespace

namespace {

// The result's per-frame curves: a song up to hold-chroma-s holds them, a longer one keeps that
// many seconds of them in memory and the rest in a temporary file (block_store.h), since a dance
// reads them long after the analysis (its report's music grid).
MusicFeatures with_result_curves(MusicContext& c) {
  const BlockLimits limits = BlockLimits::holding(c.p.hold_chroma_s * c.mf.frame_rate);
  c.mf.onset = BlockStore<float>(limits, "the song's onset curve");
  c.mf.onset.assign(c.curves.onset);
  c.mf.intensity = BlockStore<float>(limits, "the song's intensity curve");
  c.mf.intensity.assign(c.curves.melody_db);
  return std::move(c.mf);
}

// The stages after the spectral ones: they read the per-frame curves only.
MusicFeatures finish_analysis(MusicContext& c, const Loudness& loudness) {
  throw_if_interrupted();
  intensity_stage(c);
  mood_stage(c, loudness);
  if (c.mf.silent) return with_result_curves(c);
  tempo_stage(c);
  throw_if_interrupted();
  beats_stage(c);
  if (c.mf.beats.size() < 2) return with_result_curves(c);
  throw_if_interrupted();
  bars_stage(c);
  return with_result_curves(c);
}

}  // namespace

MusicFeatures analyze_music(const std::vector<float>& input, const MusicParams& p, compute::Backend& backend,
                            const std::string& name, const Loudness* measured) {
  SongLevel level;
  level.add(input.data(), input.size());
  MusicContext c = initialize_context(level, p, backend, name);
  spectral_stage(c, [&](SpectralBlocks& blocks) { blocks.push(input.data(), input.size()); });
  const Loudness loudness = measured ? *measured : measure_loudness(input, p.sample_rate, 1, name);
  return finish_analysis(c, loudness);
}

MusicFeatures analyze_music_file(const std::string& path, const MusicParams& params, compute::Backend& backend) {
  // First pass: the loudness on the source's own channels and rate, as BS.1770 measures it (a mono
  // downmix reads 3-6 dB lower, depending on how alike the channels are), and the level of the
  // analysis signal. Nothing of the song is held.
  SongLevel level;
  std::unique_ptr<LoudnessMeter> meter;
  std::vector<AudioSink> first(2);
  first[0].take = [&](const float* x, size_t frames) {
    if (!meter) meter = std::make_unique<LoudnessMeter>(first[0].rate, first[0].layout_channels, path);
    meter->push(x, frames);
  };
  first[1].sample_rate = params.sample_rate;
  first[1].channels = 1;
  first[1].take = [&](const float* x, size_t frames) { level.add(x, frames); };
  std::vector<std::string> warnings = decode_audio_blocks(path, first);
  const Loudness loudness = meter->finish();
  MusicContext c = initialize_context(level, params, backend, path);
  // Second pass: the spectral stages, block by block.
  spectral_stage(c, [&](SpectralBlocks& blocks) {
    std::vector<AudioSink> second(1);
    second[0].sample_rate = params.sample_rate;
    second[0].channels = 1;
    second[0].take = [&](const float* x, size_t frames) { blocks.push(x, frames); };
    decode_audio_blocks(path, second);  // the same stream again: its warnings are the first pass's
  });
  MusicFeatures mf = finish_analysis(c, loudness);
  warnings.erase(std::unique(warnings.begin(), warnings.end()), warnings.end());
  mf.warnings.insert(mf.warnings.begin(), warnings.begin(), warnings.end());
  return mf;
}

void MusicFeatures::beat_grid(double fps, size_t frames, const std::function<void(float)>& emit) const {
  // Each frame sums the beats nearest it, in beat order (beats ascend, so their frames do too).
  size_t i = 0;
  for (size_t f = 0; f < frames; ++f) {
    float g = 0.0f;
    for (long at; i < beats.size() && (at = std::lround(beats[i] * fps)) <= static_cast<long>(f); ++i)
      if (at == static_cast<long>(f)) g += static_cast<float>(asc_beat.empty() ? 1.0 : asc_beat[i]);
    emit(g);
  }
}

void MusicFeatures::intensity_grid(double fps, size_t frames, const std::function<void(float)>& emit) const {
  for (size_t i = 0; i < frames; ++i) {
    if (intensity.empty()) {
      emit(0.0f);
      continue;
    }
    const double t = (i / fps - frame_time0) * frame_rate;
    const double c = std::clamp(t, 0.0, double(intensity.size() - 1));
    const size_t a = static_cast<size_t>(c);
    const size_t b = std::min(a + 1, intensity.size() - 1);
    const double w = c - a;
    emit(static_cast<float>(intensity[a] * (1 - w) + intensity[b] * w));
  }
}

std::vector<float> MusicFeatures::beat_on_grid(double fps, size_t frames) const {
  std::vector<float> g;
  g.reserve(frames);
  beat_grid(fps, frames, [&g](float v) { g.push_back(v); });
  return g;
}

std::vector<float> MusicFeatures::intensity_on_grid(double fps, size_t frames) const {
  std::vector<float> g;
  g.reserve(frames);
  intensity_grid(fps, frames, [&g](float v) { g.push_back(v); });
  return g;
}

}  // namespace dg
