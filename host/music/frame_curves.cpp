#include "host/music/frame_curves.h"

#include <algorithm>
#include <cmath>

#include "host/util/interrupt.h"

namespace dg {

StripSums::StripSums(std::vector<int64_t> begin, std::vector<int64_t> end, int chord_bins)
    : chroma(begin.size(), std::array<double, 12>{}),
      timbre(begin.size(), std::array<double, kTimbreBands>{}),
      begin_(std::move(begin)),
      end_(std::move(end)) {
  if (chord_bins > 0) chord_hist.assign(begin_.size(), std::vector<double>(static_cast<size_t>(chord_bins) + 2, 0.0));
}

void StripSums::add(const SyncFrame& f) {
  while (first_ < begin_.size() && end_[first_] <= f.t) ++first_;
  last_ = std::max(last_, first_);
  while (last_ < begin_.size() && begin_[last_] <= f.t) ++last_;
  for (size_t b = first_; b < last_; ++b) {
    if (f.t >= end_[b]) continue;
    for (int q = 0; q < 12; ++q) chroma[b][q] += (*f.chroma)[q];
    for (int k = 0; k < kTimbreBands; ++k) timbre[b][k] += (*f.timbre)[k];
    if (!chord_hist.empty())
      for (size_t i = 0; i < f.peaks; ++i) chord_hist[b][f.bins[i]] += f.power[i];
  }
}

SpectralBlocks::SpectralBlocks(const MusicParams& p, compute::Backend& backend, int64_t total_samples, double peak,
                               bool hold_sync, std::function<void(const SyncFrame&)> sync)
    : p_(p), backend_(backend), peak_(peak), total_(total_samples), hold_sync_(hold_sync && !sync), sync_(std::move(sync)) {
  frames_ = compute::spectrogram_frames(total_samples, p.nfft, p.hop);
  bins_ = p.nfft / 2 + 1;
  const double bin_hz = double(p.sample_rate) / p.nfft;
  // Octave bands from lowest-band-hz up (the per-octave novelty), and the kick-and-bass band.
  band_edges_ = {1};
  for (double f = p.lowest_band_hz; f < p.sample_rate / 2.0; f *= 2) band_edges_.push_back(std::min(bins_, int(f / bin_hz) + 1));
  band_edges_.push_back(bins_);
  low_edge_ = static_cast<int>(p.low_band_hz / bin_hz) + 1;
  high_edge_ = static_cast<int>(std::ceil(p.high_band_hz / bin_hz));
  melody_lo_ = std::max(1, int(std::ceil(p.melody_min_hz / bin_hz)));
  melody_hi_ = std::min(bins_ - 2, int(std::floor(p.melody_max_hz / bin_hz)));
  chroma_lo_ = std::max(1, static_cast<int>(std::ceil(p.chroma_min_hz / bin_hz)));
  chroma_hi_ = std::min(bins_ - 1, static_cast<int>(std::floor(p.chroma_max_hz / bin_hz)));
  chord_hi_ = std::min(bins_ - 2, int(std::floor(p.chord_max_hz / bin_hz)));
  pitch_class_.assign(static_cast<size_t>(chroma_hi_) + 1, 0);
  for (int k = chroma_lo_; k <= chroma_hi_; ++k)
    pitch_class_[k] = static_cast<int>(((std::lround(12 * std::log2(k * bin_hz / 440.0)) % 12) + 12) % 12);
  // The envelope's bands, each at least one bin wide (at 22.05 kHz and 2048 points the lowest are
  // narrower than a bin), and none above the Nyquist bin.
  const double timbre_top = std::min(kTimbreMaxHz, p.sample_rate / 2.0);
  for (int k = 0; k <= kTimbreBands; ++k) {
    const double f = kTimbreMinHz * std::pow(timbre_top / kTimbreMinHz, double(k) / kTimbreBands);
    timbre_edges_[k] = std::max(k > 0 ? timbre_edges_[k - 1] + 1 : 1, static_cast<int>(std::ceil(f / bin_hz)));
  }
  for (int k = kTimbreBands; k >= 0; --k)  // keep the top edge within the spectrum, the bands non-empty
    timbre_edges_[k] = std::min(timbre_edges_[k], bins_ - (kTimbreBands - k));
  // The chroma's log compression is relative to the bin power of a sine chroma-reference-db below
  // the song's peak (the signal is peak-normalised; a periodic Hann window's peak bin holds
  // (A nfft / 4)^2): a fixed level, so that every frame is compressed alike without a pass over
  // the whole spectrogram first.
  const double amplitude = std::pow(10.0, p.chroma_reference_db / 20.0);
  chroma_reference_ = std::pow(amplitude * p.nfft / 4.0, 2.0);
  timbre_floor_ = std::pow(std::pow(10.0, p.timbre_floor_db / 20.0) * p.nfft / 4.0, 2.0);
  FrameCurves& c = curves_;
  c.frames = frames_;
  if (sync_) return;  // the second pass holds nothing
  c.onset.assign(frames_, 0.0f);
  c.band.assign(frames_, 0.0f);
  c.low_band.assign(frames_, 0.0f);
  c.high_band.assign(frames_, 0.0f);
  c.melody_db.assign(frames_, 0.0f);
  if (!hold_sync_) return;
  c.chroma.assign(frames_, {});
  c.timbre.assign(frames_, {});
  c.chord_peak_start.reserve(static_cast<size_t>(frames_) + 1);
  c.chord_peak_start.assign(1, 0);
}

void SpectralBlocks::push(const float* mono, size_t n) {
  // Never more than the first pass counted (a second decode of a damaged stream could differ).
  const int64_t room = total_ - (buffer_start_ + static_cast<int64_t>(buffer_.size()));
  n = static_cast<size_t>(std::clamp<int64_t>(static_cast<int64_t>(n), 0, room));
  for (size_t i = 0; i < n; ++i) buffer_.push_back(peak_ > 0 ? static_cast<float>(mono[i] / peak_) : mono[i]);
  const int64_t block = p_.block_frames;
  while (next_frame_ < frames_) {
    const int64_t t1 = std::min(frames_, next_frame_ + block);
    const int64_t b = std::min(frames_, t1 + 1);
    const int64_t need = (b - 1) * p_.hop + p_.nfft;  // the last sample the block reads, + 1
    if (buffer_start_ + static_cast<int64_t>(buffer_.size()) < std::min(need, total_)) return;
    process(next_frame_, t1);
    next_frame_ = t1;
    // Keep from the next block's margin frame on.
    const int64_t keep_from = std::max<int64_t>(0, (next_frame_ - 1) * p_.hop);
    if (keep_from > buffer_start_) {
      const int64_t drop = std::min<int64_t>(keep_from - buffer_start_, static_cast<int64_t>(buffer_.size()));
      buffer_.erase(buffer_.begin(), buffer_.begin() + drop);
      buffer_start_ += drop;
    }
  }
}

FrameCurves SpectralBlocks::finish() {
  // And never fewer: what a second decode fell short of counts as silence.
  const int64_t missing = total_ - (buffer_start_ + static_cast<int64_t>(buffer_.size()));
  if (missing > 0) buffer_.insert(buffer_.end(), static_cast<size_t>(missing), 0.0f);
  if (next_frame_ < frames_) process(next_frame_, frames_);
  next_frame_ = frames_;
  buffer_.clear();
  buffer_.shrink_to_fit();
  return std::move(curves_);
}

// Frames [t0, t1) from frames [a, b), one of margin each side where the song has it.
void SpectralBlocks::process(int64_t t0, int64_t t1) {
  throw_if_interrupted();
  const int64_t a = std::max<int64_t>(0, t0 - 1), b = std::min(frames_, t1 + 1), n = b - a;
  const int64_t first_sample = a * p_.hop;
  const int64_t span = std::min<int64_t>((n - 1) * p_.hop + p_.nfft, total_ - first_sample);
  const std::span<const float> signal(buffer_.data() + (first_sample - buffer_start_), static_cast<size_t>(span));
  power_.resize(static_cast<size_t>(n) * bins_);
  {
    compute::SpectrogramInput in{signal, p_.nfft, p_.hop, n};
    compute::SpectrogramOutput out{power_};
    backend_.spectrogram(in, out);
  }
  if (!sync_) onset_curves(t0, t1, a);
  if (hold_sync_ || sync_) sync_inputs(t0, t1, a);
}

// The onset curves of frames [t0, t1), from the block's power starting at frame a.
void SpectralBlocks::onset_curves(int64_t t0, int64_t t1, int64_t a) {
  const int64_t n = static_cast<int64_t>(power_.size()) / bins_;
  const size_t cells = static_cast<size_t>(n) * bins_;
  log_power_.resize(cells);
  d_.resize(cells);
  total_block_.resize(n);
  // Onsets on log-compressed power: Eq. 3's comparisons are unchanged (log is monotonic), and
  // the increases no longer depend on the loudness of the instrument that makes them.
  // Row by row over the cores: on one, this pass over every cell took 15% of a song's analysis.
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < n; ++r)
    for (size_t i = static_cast<size_t>(r) * bins_; i < static_cast<size_t>(r + 1) * bins_; ++i) log_power_[i] = std::log1p(power_[i]);
  {
    compute::OnsetInput in{log_power_, n, bins_};
    compute::OnsetOutput out{d_, total_block_};
    backend_.onset(in, out);
  }
  FrameCurves& c = curves_;
  for (int64_t t = t0; t < t1; ++t) {
    const size_t r = static_cast<size_t>(t - a);
    const float* drow = d_.data() + r * bins_;
    const float* prow = power_.data() + r * bins_;
    c.onset[t] = total_block_[r];
    // Beat-tracking novelty: d(t,f) averaged within octave bands, then summed over bands. D(t)
    // itself sums bins, so broadband noise (snares, hats: hundreds of bins) would outweigh a kick
    // drum or bass note (a few low bins); per-octave weighting hears both.
    double s = 0, low = 0, high = 0;
    for (size_t k = 0; k + 1 < band_edges_.size(); ++k) {
      if (band_edges_[k + 1] <= band_edges_[k]) continue;
      double m = 0;
      for (int f = band_edges_[k]; f < band_edges_[k + 1]; ++f) m += drow[f];
      s += m / (band_edges_[k + 1] - band_edges_[k]);
      if (band_edges_[k + 1] <= low_edge_) low += m / (band_edges_[k + 1] - band_edges_[k]);
      if (band_edges_[k] >= high_edge_) high += m / (band_edges_[k + 1] - band_edges_[k]);
    }
    c.band[t] = static_cast<float>(s);
    c.low_band[t] = static_cast<float>(low);
    c.high_band[t] = static_cast<float>(high);
    // Melody intensity (Eq. 7): spectral peaks between melody-min and melody-max Hz, summed.
    double melody = 0;
    for (int k = melody_lo_; k <= melody_hi_; ++k)
      if (prow[k] > prow[k - 1] && prow[k] >= prow[k + 1]) melody += prow[k];
    c.melody_db[t] = static_cast<float>(10.0 * std::log10(melody + 1e-6));
  }
}

// The chroma, the spectral envelope and the chord peaks of frames [t0, t1): held in the curves,
// or handed to the second pass's callback.
void SpectralBlocks::sync_inputs(int64_t t0, int64_t t1, int64_t a) {
  FrameCurves& c = curves_;
  std::array<float, 12> chroma{};
  TimbreBands timbre{};
  for (int64_t t = t0; t < t1; ++t) {
    const float* prow = power_.data() + static_cast<size_t>(t - a) * bins_;
    std::array<double, 12> v{};
    for (int k = chroma_lo_; k <= chroma_hi_; ++k) v[pitch_class_[k]] += std::log1p(prow[k] / chroma_reference_);
    for (int q = 0; q < 12; ++q) chroma[q] = static_cast<float>(v[q]);
    // The envelope: each band's mean bin power, compressed as the chroma is.
    for (int k = 0; k < kTimbreBands; ++k) {
      double sum = 0;
      for (int f = timbre_edges_[k]; f < timbre_edges_[k + 1]; ++f) sum += prow[f];
      timbre[k] = static_cast<float>(std::log1p(sum / (timbre_edges_[k + 1] - timbre_edges_[k]) / timbre_floor_));
    }
    // Eq. 5-6's spectral peaks below chord-max-hz.
    frame_bins_.clear();
    frame_power_.clear();
    for (int k = 1; k <= chord_hi_; ++k)
      if (prow[k] > prow[k - 1] && prow[k] >= prow[k + 1]) {
        frame_bins_.push_back(static_cast<uint16_t>(k));
        frame_power_.push_back(prow[k]);
      }
    if (sync_) {
      sync_(SyncFrame{t, &chroma, &timbre, frame_bins_.data(), frame_power_.data(), frame_bins_.size()});
      continue;
    }
    c.chroma[t] = chroma;
    c.timbre[t] = timbre;
    c.chord_peak_bin.insert(c.chord_peak_bin.end(), frame_bins_.begin(), frame_bins_.end());
    c.chord_peak_power.insert(c.chord_peak_power.end(), frame_power_.begin(), frame_power_.end());
    c.chord_peak_start.push_back(static_cast<uint32_t>(c.chord_peak_bin.size()));
  }
}

}  // namespace dg
