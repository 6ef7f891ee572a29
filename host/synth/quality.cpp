#include "host/synth/quality.h"

#include <algorithm>
#include <cmath>

#include "host/motion/motion.h"
#include "host/util/signal.h"

namespace dg {

namespace {

double nearest(const std::vector<double>& sorted, double t) {
  if (sorted.empty()) return 1e9;
  auto it = std::lower_bound(sorted.begin(), sorted.end(), t);
  double d = 1e9;
  if (it != sorted.end()) d = std::min(d, *it - t);
  if (it != sorted.begin()) d = std::min(d, t - *(it - 1));
  return d;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  if (n < 2) return 0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= n, mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

// The figures a viewer would see, from the joint positions (figures.h).
void viewer_figures(DanceQuality& q, const FrameStore& frames, double fps, const std::vector<double>& beats,
                    StridedView<float> asc_intensity) {
  FigureParams p;
  p.descriptor_limits = frames.limits();
  q.figures = motion_figures(PoseView(frames, &OutputFrame::joints), fps, 0, p);
  const double end = (frames.size() - 1) / fps;
  std::vector<double> in_range;
  for (double b : beats)
    if (b <= end) in_range.push_back(b);
  q.beat_alignment_significant = beat_alignment_score(q.figures.kinematic_beats_s, in_range);
  // The same beats shifted off the beat (a dance that aligns by chance scores the same there).
  if (in_range.size() >= 2) {
    const double period = (in_range.back() - in_range.front()) / (in_range.size() - 1);
    double sum = 0;
    int shifts = 0;
    for (double frac = 0.15; frac <= 0.851; frac += 0.1, ++shifts) {
      std::vector<double> shifted;
      for (double b : in_range) shifted.push_back(b + frac * period);
      sum += beat_alignment_score(q.figures.kinematic_beats_s, shifted);
    }
    q.beat_alignment_shifted = sum / shifts;
  }
  // Energy in the song's loud and quiet thirds (by ASC_intensity on the output grid).
  const size_t n = std::min(q.figures.speed.size(), asc_intensity.size());
  if (n >= 3) {
    std::vector<size_t> order(n);
    std::vector<float> key(n);  // held: the sort reads it in no order
    for (size_t i = 0; i < n; ++i) order[i] = i, key[i] = asc_intensity[i];
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key[a] < key[b]; });
    double lo = 0, hi = 0;
    const size_t third = n / 3;
    for (size_t i = 0; i < third; ++i) lo += q.figures.speed[order[i]], hi += q.figures.speed[order[n - 1 - i]];
    q.energy_quiet = lo / third;
    q.energy_loud = hi / third;
  }
}

}  // namespace

DanceQuality evaluate_dance(const FrameStore& frames, double fps, const std::vector<double>& beats,
                            StridedView<float> asc_intensity, double window, double sigma) {
  DanceQuality q;
  if (frames.size() < 3) return q;
  // Hand keyframes of the result, with the same analysis as the library's clips, on the frames
  // where they are.
  {
    MotionParams mp;
    mp.fps = fps;
    const PoseView poses(frames, &OutputFrame::joints);
    const HandStops stops = hand_stops(poses, StridedView<BodyFrame>(frames, &OutputFrame::body), fps, body_height(poses), mp);
    for (int h = 0; h < 2; ++h)
      for (int f : stops.keyframes[h]) q.keyframes_s.push_back(f / fps);
  }
  std::sort(q.keyframes_s.begin(), q.keyframes_s.end());
  // Kinematic beats: local minima of the mean joint speed.
  std::vector<double> speed(frames.size(), 0.0);
  for (size_t f = 1; f + 1 < frames.size(); ++f) {
    double s = 0;
    for (int k = 0; k < kModelJoints; ++k) s += glm::length(frames[f + 1].joints[k] - frames[f - 1].joints[k]) * fps / 2;
    speed[f] = s / static_cast<double>(kModelJoints);
  }
  speed.front() = speed[1];
  speed.back() = speed[speed.size() - 2];
  gaussian_smooth(speed, 1.0);
  for (size_t f = 1; f + 1 < speed.size(); ++f)
    if (speed[f] < speed[f - 1] && speed[f] <= speed[f + 1]) q.kinematic_beats_s.push_back(f / fps);
  int hits = 0, n = 0;
  double bas = 0;
  const double end = (frames.size() - 1) / fps;
  for (double b : beats) {
    if (b > end) continue;
    ++n;
    if (nearest(q.keyframes_s, b) <= window) ++hits;
    const double d = nearest(q.kinematic_beats_s, b);
    bas += std::exp(-d * d / (2 * sigma * sigma));
  }
  q.beat_hit_fraction = n ? double(hits) / n : 0;
  q.beat_alignment = n ? bas / n : 0;
  std::vector<double> mi, ai;
  for (size_t f = 0; f < frames.size() && f < asc_intensity.size(); ++f) {
    mi.push_back(frames[f].mc_intensity);
    ai.push_back(asc_intensity[f]);
  }
  q.intensity_correlation = pearson(mi, ai);
  viewer_figures(q, frames, fps, beats, asc_intensity);
  return q;
}

}  // namespace dg
