#include "host/synth/quality.h"

#include <algorithm>
#include <cmath>

#include "host/motion/motion.h"
#include "host/util/series.h"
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

// Pearson's r of the first n values of two series (a view of a vector or of a store each).
template <class A, class B>
double pearson(const A& a, const B& b, size_t n) {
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
  p.frame_limits = frames.limits();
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
  // Energy in the song's loud and quiet thirds (by ASC_intensity on the output grid): the frames
  // a stable sort by ASC_intensity puts first and last (ties by frame), found by rank and summed
  // in frame order, so that no per-frame order is held.
  const size_t n = std::min(q.figures.speed.size(), asc_intensity.size());
  if (n >= 3) {
    const size_t third = n / 3;
    auto visit = [&](const std::function<void(double)>& emit) {
      for (size_t i = 0; i < n; ++i) emit(asc_intensity[i]);
    };
    const double quiet_bar = order_statistic(visit, [third](size_t) { return third - 1; });
    const double loud_bar = order_statistic(visit, [third, n](size_t) { return n - third; });
    // Every frame strictly past a bar is in its third; the ties at the bars fill the rest, the
    // quiet third's first ones and the loud third's last ones in frame order.
    size_t below = 0, above = 0, at_loud_bar = 0;
    for (size_t i = 0; i < n; ++i) {
      const float key = asc_intensity[i];
      below += key < quiet_bar, above += key > loud_bar, at_loud_bar += key == loud_bar;
    }
    size_t quiet_ties_left = third - below, loud_ties_seen = 0;
    const size_t loud_ties_skipped = at_loud_bar - (third - above);
    double lo = 0, hi = 0;
    for (size_t i = 0; i < n; ++i) {
      const double key = asc_intensity[i], v = q.figures.speed[i];
      if (key < quiet_bar || (key == quiet_bar && quiet_ties_left > 0 && quiet_ties_left--)) lo += v;
      if (key > loud_bar || (key == loud_bar && loud_ties_seen++ >= loud_ties_skipped)) hi += v;
    }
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
    const auto keyframes =
        hand_keyframes(poses, StridedView<BodyFrame>(frames, &OutputFrame::body), fps, body_height(poses), mp, frames.limits());
    for (int h = 0; h < 2; ++h)
      for (int f : keyframes[h]) q.keyframes_s.push_back(f / fps);
  }
  std::sort(q.keyframes_s.begin(), q.keyframes_s.end());
  // Kinematic beats: local minima of the mean joint speed.
  BlockStore<double> speed(frames.limits(), "the dance's per-frame figures");
  speed.resize(frames.size());
  for (size_t f = 1; f + 1 < frames.size(); ++f) {
    double s = 0;
    for (int k = 0; k < kModelJoints; ++k) s += glm::length(frames[f + 1].joints[k] - frames[f - 1].joints[k]) * fps / 2;
    speed[f] = s / static_cast<double>(kModelJoints);
  }
  speed[0] = speed[1];
  speed[speed.size() - 1] = speed[speed.size() - 2];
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
  q.intensity_correlation = pearson(StridedView<float>(frames, &OutputFrame::mc_intensity), asc_intensity,
                                    std::min(frames.size(), asc_intensity.size()));
  viewer_figures(q, frames, fps, beats, asc_intensity);
  return q;
}

}  // namespace dg
