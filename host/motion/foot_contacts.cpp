#include "host/motion/foot_contacts.h"

#include <algorithm>
#include <cmath>

#include "host/util/series.h"
#include "host/util/signal.h"

namespace dg {

double floor_height(PoseView poses, int joint) {
  return percentile_of(
      [&](const std::function<void(double)>& emit) {
        for (size_t f = 0; f < poses.size(); ++f) emit(poses[f][joint].y);
      },
      0.02);
}

double horizontal_speed_at(PoseView poses, int joint, double fps, size_t f) {
  const size_t n = poses.size();
  if (n < 2) return 0;
  const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
  const glm::dvec3 d = poses[b][joint] - poses[a][joint];
  return std::hypot(d.x, d.z) * fps / double(b - a);
}

std::vector<double> horizontal_speed(PoseView poses, int joint, double fps) {
  std::vector<double> v(poses.size());
  for (size_t f = 0; f < poses.size(); ++f) v[f] = horizontal_speed_at(poses, joint, fps, f);
  return v;
}

FootContactParams foot_contact_params(const MotionParams& p) {
  return {p.contact_height, p.release_height, p.contact_speed, p.release_speed, p.min_contact};
}

FootContacts detect_foot_contacts(PoseView poses, double fps, double h, const FootContactParams& p) {
  const size_t n = poses.size();
  FootContacts out;
  if (h <= 0) h = body_height(poses);
  if (h <= 0) h = 1.0;
  for (int foot = 0; foot < 2; ++foot) {
    std::vector<uint8_t> on(n, 0);
    if (n < 2) {
      out[foot].assign(on);
      continue;
    }
    const int ankle = ankle_of(foot), toe = toe_of(foot);
    const double floor_a = floor_height(poses, ankle), floor_t = floor_height(poses, toe);
    const std::vector<double> ankle_speed = horizontal_speed(poses, ankle, fps);
    bool planted = false;
    for (size_t f = 0; f < n; ++f) {
      const double height = std::min(poses[f][ankle].y - floor_a, poses[f][toe].y - floor_t) / h;
      const double speed = ankle_speed[f] / h;
      if (planted) planted = height <= p.release_height && speed <= p.release_speed;
      else planted = height <= p.contact_height && speed <= p.contact_speed;
      on[f] = planted;
    }
    // Drop contacts too short to be a step.
    const int64_t shortest = std::max<int64_t>(1, std::lround(p.min_contact * fps));
    for (size_t f = 0; f < n;) {
      if (!on[f]) {
        ++f;
        continue;
      }
      size_t e = f;
      while (e < n && on[e]) ++e;
      if (static_cast<int64_t>(e - f) < shortest) std::fill(on.begin() + f, on.begin() + e, 0);
      f = e;
    }
    out[foot].assign(on);
  }
  return out;
}

std::vector<ContactRun> contact_runs(const FootContacts& contacts) {
  std::vector<ContactRun> runs;
  for (int foot = 0; foot < 2; ++foot) {
    const auto& on = contacts[foot];
    for (size_t f = 0; f < on.size();) {
      if (!on[f]) {
        ++f;
        continue;
      }
      size_t e = f;
      while (e + 1 < on.size() && on[e + 1]) ++e;
      runs.push_back({foot, static_cast<int64_t>(f), static_cast<int64_t>(e)});
      f = e + 1;
    }
  }
  return runs;
}

}  // namespace dg
