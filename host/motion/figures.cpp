#include "host/motion/figures.h"

#include <algorithm>
#include <cmath>

#include "host/motion/foot_contacts.h"
#include "host/util/series.h"
#include "host/util/signal.h"

namespace dg {

const int kMajorJointIndex[kMajorJoints] = {kLThigh, kRThigh, kLKnee, kRKnee, kLAnkle, kRAnkle,
                                            kLElbow, kRElbow, kLWrist, kRWrist, kHead};

namespace {

// Frame f's major-joint speed (n >= 2).
double major_joint_speed_at(PoseView poses, size_t f, double fps, double h) {
  const size_t n = poses.size();
  const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
  double s = 0;
  for (int k : kMajorJointIndex) s += glm::length(poses[b][k] - poses[a][k]);
  return s / kMajorJoints * fps / double(b - a) / h;
}

}  // namespace

std::vector<double> major_joint_speed(PoseView poses, double fps, double h) {
  const size_t n = poses.size();
  std::vector<double> speed(n, 0.0);
  if (n < 2) return speed;
  for (size_t f = 0; f < n; ++f) speed[f] = major_joint_speed_at(poses, f, fps, h);
  return speed;
}

glm::dvec3 root_point(const Pose& p) { return 0.5 * (p[kLThigh] + p[kRThigh]); }

std::vector<double> root_speed(const std::vector<glm::dvec3>& roots, double fps, double h) {
  std::vector<double> v(roots.size());
  for (size_t f = 0; f < roots.size(); ++f) v[f] = root_speed_at(roots, f, fps, h);
  return v;
}

namespace {

// Frame f's root speed, as root_speed(roots) gives it from the frames' root points.
double root_speed_at(PoseView poses, size_t f, double fps, double h) {
  const size_t n = poses.size();
  const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
  return a == b ? 0 : glm::length(root_point(poses[b]) - root_point(poses[a])) * fps / double(b - a) / h;
}

}  // namespace

std::vector<double> root_speed(PoseView poses, double fps, double h) {
  std::vector<glm::dvec3> roots(poses.size());
  for (size_t f = 0; f < poses.size(); ++f) roots[f] = root_point(poses[f]);
  return root_speed(roots, fps, h);
}

namespace {

// The major joints relative to the root, rotated so that the pelvis faces +Z: the pose a
// viewer would call the same wherever and whichever way the dancer stands.
std::array<glm::dvec3, kMajorJoints> canonical_pose(const Pose& p) {
  const glm::dvec3 across = p[kRThigh] - p[kLThigh];
  const double yaw = std::atan2(across.z, across.x);  // rotate `across` onto +X
  const double c = std::cos(yaw), s = std::sin(yaw);
  std::array<glm::dvec3, kMajorJoints> out;
  for (int i = 0; i < kMajorJoints; ++i) {
    const glm::dvec3 d = p[kMajorJointIndex[i]] - p[kHips];
    out[i] = glm::dvec3(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
  }
  return out;
}

double repeat_fraction(PoseView poses, double fps, double h, const FigureParams& p) {
  const size_t n = poses.size();
  const size_t gap = static_cast<size_t>(std::ceil(p.repeat_min_gap * fps));
  if (n <= gap) return 0;
  using Descriptor = std::array<glm::dvec3, kMajorJoints>;
  // A long dance's descriptors go to a file as its frames do, and the history is scanned a block
  // at a time.
  BlockStore<Descriptor> c(p.frame_limits, "the dance's pose descriptors");
  for (size_t f = 0; f < n; ++f) c.push_back(canonical_pose(poses[f]));
  const double limit = p.repeat_distance * h * kMajorJoints;  // on the sum of distances
  const size_t block = c.limits().block_records;
  size_t repeats = 0;
  for (size_t f = gap; f < n; ++f) {
    const Descriptor at = c[f];
    bool repeated = false;
    for (size_t first = 0; first + gap <= f && !repeated; first += block) {
      const Descriptor* earlier = c.block(first / block);
      const size_t count = std::min(block, f - gap - first + 1);
      for (size_t k = 0; k < count; ++k) {
        double d = 0;
        for (int i = 0; i < kMajorJoints && d <= limit; ++i) d += glm::length(at[i] - earlier[k][i]);
        if (d <= limit) {
          repeated = true;
          break;
        }
      }
    }
    repeats += repeated;
  }
  return double(repeats) / n;
}

template <class Series>  // a vector, or a BlockStore: the same beats
std::vector<double> kinematic_beats(const Series& speed, double fps, const FigureParams& p) {
  Series s = speed;
  gaussian_smooth(s, p.beat_smooth * fps);
  const int n = static_cast<int>(s.size()), w = std::max(1, static_cast<int>(std::lround(p.beat_window * fps)));
  std::vector<double> beats;
  for (int f = 1; f + 1 < n; ++f) {
    if (!(s[f] < s[f - 1] && s[f] <= s[f + 1])) continue;
    const double before = *std::max_element(s.begin() + std::max(0, f - w), s.begin() + f + 1);
    const double after = *std::max_element(s.begin() + f, s.begin() + std::min(n, f + w + 1));
    if (before - s[f] >= p.beat_rise && after - s[f] >= p.beat_rise) beats.push_back(f / fps);
  }
  return beats;
}

}  // namespace

// Per ankle and frame: its horizontal speed (h/s) where it is on the floor, else -1.
std::array<std::vector<double>, 2> foot_slide_samples(PoseView poses, double fps, double h,
                                                      const FigureParams& p) {
  std::array<std::vector<double>, 2> out;
  for (int foot = 0; foot < 2; ++foot) {
    const int ankle = foot == 0 ? kLAnkle : kRAnkle;
    const double floor = floor_height(poses, ankle);
    out[foot] = horizontal_speed(poses, ankle, fps);
    for (size_t f = 0; f < poses.size(); ++f)
      out[foot][f] = poses[f][ankle].y > floor + p.floor_height * h ? -1.0 : out[foot][f] / h;
  }
  return out;
}

namespace {

// The figures below read the poses in passes and hold no per-frame array: a dance's poses may
// be in a file (frame_store.h). Each sums what foot_slide_samples and the per-frame forms give,
// in the same order, and takes its percentiles by rank (series.h), so the values are theirs.
double foot_slide(PoseView poses, double fps, double h, const FigureParams& p) {
  double slide = 0;
  size_t on_floor = 0;
  for (int foot = 0; foot < 2; ++foot) {
    const int ankle = ankle_of(foot);
    const double floor = floor_height(poses, ankle);
    for (size_t f = 0; f < poses.size(); ++f)
      if (poses[f][ankle].y <= floor + p.floor_height * h) slide += horizontal_speed_at(poses, ankle, fps, f) / h, ++on_floor;
  }
  return on_floor ? slide / on_floor : 0;
}

double foot_sink(PoseView poses, double fps, double h) {
  double deepest = 0;
  for (int foot = 0; foot < 2; ++foot) {
    const int ankle = ankle_of(foot);
    auto at_rest = [&](size_t f) { return horizontal_speed_at(poses, ankle, fps, f) < 0.1 * h; };
    size_t resting = 0;
    double lowest = 1e300;
    for (size_t f = 0; f < poses.size(); ++f) {
      resting += at_rest(f);
      lowest = std::min(lowest, poses[f][ankle].y);
    }
    if (resting == 0) continue;  // a foot never at rest has no rest to sink under
    const double rest = percentile_of(
        [&](const std::function<void(double)>& emit) {
          for (size_t f = 0; f < poses.size(); ++f)
            if (at_rest(f)) emit(poses[f][ankle].y);
        },
        0.1);
    deepest = std::max(deepest, (rest - lowest) / h);
  }
  return deepest;
}

double root_speed_p999(PoseView poses, double fps, double h) {
  return percentile_of(
      [&](const std::function<void(double)>& emit) {
        for (size_t f = 0; f < poses.size(); ++f) emit(root_speed_at(poses, f, fps, h));
      },
      0.999);
}

double ankle_accel_p999(PoseView poses, double fps, double h) {
  return percentile_of(
      [&](const std::function<void(double)>& emit) {
        for (size_t f = 1; f + 1 < poses.size(); ++f)
          for (int ankle : {kLAnkle, kRAnkle})
            emit(glm::length(poses[f + 1][ankle] - 2.0 * poses[f][ankle] + poses[f - 1][ankle]) * fps * fps / h);
      },
      0.999);
}

double physical_foot_contact(PoseView poses, double fps) {
  const size_t n = poses.size();
  if (n < 3) return 0;
  const double dt = 1 / fps;
  auto acc_at = [&](size_t f) {
    const glm::dvec3 v0 = (poses[f + 1][kHips] - poses[f][kHips]) / dt, v1 = (poses[f + 2][kHips] - poses[f + 1][kHips]) / dt;
    glm::dvec3 a = (v1 - v0) / dt;
    a.y = std::max(a.y, 0.0);  // falling is free; only pushing up needs a foot
    return glm::length(a);
  };
  double top = acc_at(0);
  for (size_t f = 1; f + 2 < n; ++f) top = std::max(top, acc_at(f));
  if (top <= 0) return 0;
  double loss = 0;
  for (size_t f = 0; f + 2 < n; ++f) {
    double leg[2];
    for (int side = 0; side < 2; ++side) {
      double least = 1e300;
      for (int j : {side == 0 ? kLAnkle : kRAnkle, side == 0 ? kLToe : kRToe}) {
        const glm::dvec3 d = poses[f + 2][j] - poses[f + 1][j];
        least = std::min(least, std::hypot(d.x, d.z));
      }
      leg[side] = least;
    }
    loss += leg[0] * leg[1] * acc_at(f) / top;
  }
  return loss / double(n - 2) * 10000;
}

}  // namespace

MotionFigures motion_figures(PoseView poses, double fps, double h, const FigureParams& p) {
  MotionFigures m;
  m.body_height = h > 0 ? h : body_height(poses);
  if (poses.size() < 2 || m.body_height <= 0) return m;
  m.speed = BlockStore<double>(p.frame_limits, "the dance's per-frame figures");
  for (size_t f = 0; f < poses.size(); ++f) m.speed.push_back(major_joint_speed_at(poses, f, fps, m.body_height));
  double sum = 0;
  size_t still = 0;
  for (double v : m.speed) sum += v, still += v < p.still_speed;
  m.energy = sum / m.speed.size();
  m.still_fraction = double(still) / m.speed.size();
  m.repeat_fraction = repeat_fraction(poses, fps, m.body_height, p);
  m.kinematic_beats_s = kinematic_beats(m.speed, fps, p);
  m.foot_slide = foot_slide(poses, fps, m.body_height, p);
  m.foot_sink = foot_sink(poses, fps, m.body_height);
  m.root_speed_p999 = root_speed_p999(poses, fps, m.body_height);
  m.ankle_accel_p999 = ankle_accel_p999(poses, fps, m.body_height);
  m.pfc = physical_foot_contact(poses, fps);
  return m;
}

MotionFigures library_figures(const MotionLibrary& lib, size_t repeat_budget_frames) {
  MotionFigures all;
  double frames = 0, repeat_frames = 0, h = 0;
  int clips = 0;
  for (const MotionClip& c : lib.clips) {
    if (c.size() < 2) continue;
    const bool with_repeat = repeat_frames + c.size() <= repeat_budget_frames;
    FigureParams p;
    if (!with_repeat) p.repeat_min_gap = 1e9;  // no pair qualifies: the all-pairs scan is skipped
    MotionFigures m = motion_figures(c.poses, c.fps, 0, p);
    const double n = static_cast<double>(c.size());
    all.energy += m.energy * n;
    all.still_fraction += m.still_fraction * n;
    all.foot_slide += m.foot_slide * n;
    all.pfc += m.pfc;  // eval_pfc.py: the mean over files
    ++clips;
    all.root_speed_p999 = std::max(all.root_speed_p999, m.root_speed_p999);
    all.ankle_accel_p999 = std::max(all.ankle_accel_p999, m.ankle_accel_p999);
    all.foot_sink = std::max(all.foot_sink, m.foot_sink);
    h += m.body_height * n;
    frames += n;
    if (with_repeat) {
      all.repeat_fraction += m.repeat_fraction * n;
      repeat_frames += n;
    }
  }
  if (frames > 0) all.energy /= frames, all.still_fraction /= frames, all.foot_slide /= frames, all.body_height = h / frames;
  if (repeat_frames > 0) all.repeat_fraction /= repeat_frames;
  if (clips > 0) all.pfc /= clips;
  return all;
}

double played_frames_foot_slide(const MotionLibrary& lib, StridedView<int64_t> frames) {
  std::vector<std::array<std::vector<double>, 2>> samples(lib.clips.size());
  double slide = 0;
  size_t on_floor = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int64_t g = frames[i];
    if (g < 0) continue;
    const auto [c, f] = lib.locate(g);
    const MotionClip& clip = lib.clips[c];
    if (clip.size() < 2) continue;
    if (samples[c][0].empty()) samples[c] = foot_slide_samples(clip.poses, clip.fps, clip.body_height, FigureParams{});
    for (int foot = 0; foot < 2; ++foot)
      if (samples[c][foot][f] >= 0) slide += samples[c][foot][f], ++on_floor;
  }
  return on_floor ? slide / on_floor : 0;
}

double beat_alignment_score(const std::vector<double>& kin, const std::vector<double>& beats, double sigma) {
  if (beats.empty()) return 0;
  double bas = 0;
  for (double b : beats) {
    auto it = std::lower_bound(kin.begin(), kin.end(), b);
    double d = 1e9;
    if (it != kin.end()) d = std::min(d, *it - b);
    if (it != kin.begin()) d = std::min(d, b - *(it - 1));
    bas += std::exp(-d * d / (2 * sigma * sigma));
  }
  return bas / beats.size();
}

}  // namespace dg
