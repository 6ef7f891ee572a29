#include "host/motion/foot_contacts.h"

#include <algorithm>
#include <cmath>

#include "host/util/signal.h"

namespace dg {
namespace {

}  // namespace

FootContactParams foot_contact_params(const MotionParams& p) {
  return {p.contact_height, p.release_height, p.contact_speed, p.release_speed, p.min_contact};
}

FootContacts detect_foot_contacts(const std::vector<Pose>& poses, double fps, double h, const FootContactParams& p) {
  const size_t n = poses.size();
  FootContacts out;
  if (h <= 0) h = body_height(poses);
  if (h <= 0) h = 1.0;
  for (int foot = 0; foot < 2; ++foot) {
    std::vector<uint8_t>& on = out[foot];
    on.assign(n, 0);
    if (n < 2) continue;
    const int ankle = ankle_of(foot), toe = toe_of(foot);
    std::vector<double> ya(n), yt(n);
    for (size_t f = 0; f < n; ++f) ya[f] = poses[f][ankle].y, yt[f] = poses[f][toe].y;
    const double floor_a = percentile(ya, 0.02), floor_t = percentile(yt, 0.02);
    bool planted = false;
    for (size_t f = 0; f < n; ++f) {
      const double height = std::min(ya[f] - floor_a, yt[f] - floor_t) / h;
      const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
      const glm::dvec3 d = poses[b][ankle] - poses[a][ankle];
      const double speed = std::hypot(d.x, d.z) * fps / double(b - a) / h;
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
