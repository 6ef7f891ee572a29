#include "host/synth/beat_snap.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/quaternion.hpp>
#include <limits>
#include <stdexcept>

#include "host/motion/figures.h"
#include "host/util/series.h"
#include "host/util/signal.h"

namespace dg {

namespace {

// An anchor of the warp: output frame u shows unwarped frame s.
struct Anchor {
  double s = 0, u = 0, weight = 0;
};

bool keeps_rate(const Anchor& a, const Anchor& b, double rate) {
  const double ds = b.s - a.s, du = b.u - a.u;
  if (ds <= 0 || du <= 0) return false;
  const double speed = ds / du;
  return speed <= 1 + rate && speed >= 1 / (1 + rate);
}

// The chain of anchors from the first (0, 0) to the last (n-1, n-1) of greatest total weight whose
// consecutive pairs keep the rate (the heaviest path through a DAG, in order of s). Two anchors
// further apart than `far` frames always keep it (both are within `reach` of the diagonal), so
// only the nearer predecessors are tested one by one; the rest come from a running maximum.
std::vector<Anchor> best_chain(std::vector<Anchor> nodes, double rate, double far) {
  std::sort(nodes.begin(), nodes.end(), [](const Anchor& a, const Anchor& b) { return a.s != b.s ? a.s < b.s : a.u < b.u; });
  const size_t n = nodes.size();
  const double none = -std::numeric_limits<double>::infinity();
  std::vector<double> best(n, none);
  std::vector<int> from(n, -1);
  best[0] = 0;
  size_t settled = 0;  // nodes[0 .. settled) are all further than `far` before the current one
  double settled_best = none;
  int settled_arg = -1;
  for (size_t j = 1; j < n; ++j) {
    while (settled < j && nodes[settled].s <= nodes[j].s - far) {
      if (best[settled] > settled_best) settled_best = best[settled], settled_arg = static_cast<int>(settled);
      ++settled;
    }
    double b = settled_best;
    int arg = settled_arg;
    for (size_t i = settled; i < j; ++i)
      if (best[i] > b && keeps_rate(nodes[i], nodes[j], rate)) b = best[i], arg = static_cast<int>(i);
    if (arg < 0) continue;
    best[j] = b + nodes[j].weight;
    from[j] = arg;
  }
  std::vector<Anchor> chain;
  for (int k = static_cast<int>(n) - 1; k >= 0; k = from[k]) chain.push_back(nodes[k]);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

// Drops anchors until no stretch between two is sped up past the root-speed limit. A merged
// stretch's speed lies between its parts' (a mediant), so the rate bound still holds.
void keep_root_speed(std::vector<Anchor>& chain, const BlockStore<double>& root, double limit) {
  for (bool changed = true; changed;) {
    changed = false;
    for (size_t k = 0; k + 1 < chain.size(); ++k) {
      const Anchor &a = chain[k], &b = chain[k + 1];
      const double speed = (b.s - a.s) / (b.u - a.u);
      if (speed <= 1) continue;
      const size_t s0 = static_cast<size_t>(std::floor(a.s)), s1 = std::min(root.size() - 1, static_cast<size_t>(std::ceil(b.s)));
      const double fastest = *std::max_element(root.begin() + s0, root.begin() + s1 + 1);
      if (fastest * speed <= limit) continue;
      // The interior end of lesser weight goes (an end of the dance stays).
      const size_t drop = k == 0 ? 1 : k + 2 == chain.size() ? k : (a.weight <= b.weight ? k : k + 1);
      chain.erase(chain.begin() + static_cast<std::ptrdiff_t>(drop));
      changed = true;
      break;
    }
  }
}

}  // namespace

double library_root_speed_limit(const MotionLibrary& lib) {
  double limit = 0;
  for (const MotionClip& c : lib.clips)
    if (c.size() > 1 && c.body_height > 0) limit = std::max(limit, percentile(root_speed(c.poses, c.fps, c.body_height), 0.999));
  return limit;
}

BeatSnap beat_snap(const MotionGraph& g, const Choreography& ch, const std::vector<double>& beats,
                   const std::vector<double>& asc_beat, double reach, double rate, double root_speed_limit) {
  BeatSnap snap;
  const size_t n = ch.items.size();
  snap.source = BlockStore<double>(ch.items.limits(), "the beat snap's warp");
  snap.source.resize(n);
  for (size_t i = 0; i < n; ++i) snap.source[i] = static_cast<double>(i);
  if (n < 3) return snap;
  const double last = static_cast<double>(n - 1), reach_frames = reach * ch.fps;
  std::vector<Anchor> nodes{{0, 0, 0}, {last, last, 0}};
  for (size_t i = 0; i < n; ++i) {
    const PlayItem& it = ch.items[i];
    if (it.frame < 0) continue;  // transition frames carry no keyframe of their own
    auto [c, f] = g.library.locate(it.frame);
    const MotionClip& clip = g.library.clips[c];
    for (int h = 0; h < 2; ++h) {
      const auto& kf = clip.keyframes[h];
      const auto at = std::lower_bound(kf.begin(), kf.end(), f);
      if (at == kf.end() || *at != f) continue;
      ++snap.keyframes;
      if (reach_frames <= 0 || beats.empty()) continue;
      // The nearest beat, on the output grid.
      const double t = static_cast<double>(i) / ch.fps;
      size_t b = static_cast<size_t>(std::lower_bound(beats.begin(), beats.end(), t) - beats.begin());
      if (b == beats.size() || (b > 0 && t - beats[b - 1] < beats[b] - t)) --b;
      const double u = beats[b] * ch.fps;
      if (std::abs(u - static_cast<double>(i)) > reach_frames || u <= 0 || u >= last) continue;
      const double strength = clip.stop_strength[h][static_cast<size_t>(at - kf.begin())];
      nodes.push_back({static_cast<double>(i), u, strength * (b < asc_beat.size() ? std::max(0.0, asc_beat[b]) : 1.0)});
    }
  }
  if (nodes.size() == 2 || rate <= 0) return snap;
  const double far = 2 * reach_frames * (1 + rate) / rate + 1;
  std::vector<Anchor> chain = best_chain(std::move(nodes), rate, far);
  // The unwarped dance's standing heights and root points, in stores with the play list's limits.
  BlockStore<double> heights(ch.items.limits(), "the beat snap's heights");
  BlockStore<glm::dvec3> roots(ch.items.limits(), "the beat snap's root path");
  for (PoseStream poses(g, ch); poses.made() < poses.size();) {
    const Pose& p = poses.next().pose.joints;
    heights.push_back(standing_height(p));
    roots.push_back(root_point(p));
  }
  const double h = median_of([&](const std::function<void(double)>& emit) {
    for (double v : heights) emit(v);
  });
  if (h > 0) {
    BlockStore<double> root(ch.items.limits(), "the beat snap's root speeds");
    for (size_t f = 0; f < roots.size(); ++f) root.push_back(root_speed_at(roots, f, ch.fps, h));
    keep_root_speed(chain, root, root_speed_limit);
  }
  snap.snapped = static_cast<int>(chain.size()) - 2;
  for (const Anchor& a : chain) snap.anchors.push_back({a.u, a.s});
  for (size_t k = 0; k + 1 < chain.size(); ++k) {
    const Anchor &a = chain[k], &b = chain[k + 1];
    const double speed = (b.s - a.s) / (b.u - a.u);
    snap.max_rate = std::max({snap.max_rate, speed, 1 / speed});
    const size_t u0 = static_cast<size_t>(std::ceil(a.u)), u1 = static_cast<size_t>(std::floor(b.u));
    for (size_t u = u0; u <= u1 && u < n; ++u) snap.source[u] = a.s + (static_cast<double>(u) - a.u) * speed;
  }
  return snap;
}

namespace {

// The two frames of an n-frame sequence around fractional frame s, and the weight of the second.
struct Blend {
  size_t a, b;
  double w;
};
Blend blend_at(double s, size_t n) {
  s = std::clamp(s, 0.0, static_cast<double>(n - 1));
  const size_t a = static_cast<size_t>(std::floor(s));
  return {a, std::min(a + 1, n - 1), s - static_cast<double>(a)};
}

// The frame a fraction w of the way from A to B.
OutputFrame warped_between(const PosedFrame& A, const PosedFrame& B, double w) {
  OutputFrame o;
  o.body.t = glm::mix(A.pose.body.t, B.pose.body.t, w);
  o.body.R = glm::mat3_cast(glm::slerp(glm::quat_cast(A.pose.body.R), glm::quat_cast(B.pose.body.R), w));
  o.joints[kHips] = o.body.t;
  const Pose &a = A.pose.joints, &b = B.pose.joints;
  for (int l = 0; l < kLinks; ++l) {
    const Link& k = kModelLinks[l];
    const glm::dvec3 link = glm::normalize(glm::mix(A.links[l], B.links[l], w));
    const double len = (1 - w) * glm::length(a[k.to] - a[k.from]) + w * glm::length(b[k.to] - b[k.from]);
    o.joints[k.to] = o.joints[k.from] + o.body.R * link * len;
  }
  o.mc_stop = static_cast<float>((1 - w) * A.pose.mc_stop + w * B.pose.mc_stop);
  o.mc_intensity = static_cast<float>((1 - w) * A.pose.mc_intensity + w * B.pose.mc_intensity);
  return o;
}

}  // namespace

std::vector<OutputFrame> warp_frames(const std::vector<PosedFrame>& frames, const BeatSnap& snap) {
  std::vector<OutputFrame> out;
  if (snap.identity()) {
    for (const PosedFrame& f : frames) out.push_back(f.pose);
    return out;
  }
  out.resize(snap.source.size());
  const size_t n = frames.size();
  for (size_t i = 0; i < out.size(); ++i) {
    const auto [a, b, w] = blend_at(snap.source[i], n);
    out[i] = w < 1e-9 || a == b ? frames[a].pose : warped_between(frames[a], frames[b], w);
  }
  return out;
}

FrameStore warp_frames(PoseStream poses, const BeatSnap& snap, FrameStore out) {
  const size_t n = poses.size();
  if (snap.identity()) {
    while (poses.made() < n) out.push_back(poses.next().pose);
    return out;
  }
  // held[k % 2] is frame k of the dance, for the last two frames made.
  std::array<PosedFrame, 2> held;
  auto make_through = [&](size_t k) {
    while (poses.made() <= k) {
      const size_t at = poses.made();
      held[at % 2] = poses.next();
    }
  };
  for (size_t i = 0; i < snap.source.size(); ++i) {
    const auto [a, b, w] = blend_at(snap.source[i], n);
    // The source never goes back (blend_at's a is non-decreasing in i): frame a is the last or the
    // one before, since b = a + 1 at most.
    make_through(b);
    if (poses.made() > a + 2) throw std::logic_error("beat snap: the warp's source went back");
    out.push_back(w < 1e-9 || a == b ? held[a % 2].pose : warped_between(held[a % 2], held[b % 2], w));
  }
  return out;
}

FrameCurve warp_feature(const FrameCurve& feature, const BeatSnap& snap) {
  if (snap.identity() || feature.empty()) return feature;
  FrameCurve out(feature.limits(), "the dance's feature curves");
  out.resize(snap.source.size());
  const size_t n = feature.size();
  for (size_t i = 0; i < out.size(); ++i) {
    const auto [a, b, w] = blend_at(snap.source[i], n);
    out[i] = static_cast<float>((1 - w) * feature[a] + w * feature[b]);
  }
  return out;
}

FootContacts warp_contacts(const FootContacts& contacts, const BeatSnap& snap) {
  if (snap.identity()) return contacts;
  FootContacts out;
  for (int foot = 0; foot < 2; ++foot) {
    const auto& c = contacts[foot];
    if (c.empty()) continue;
    out[foot] = BlockStore<uint8_t>(c.limits(), "the dance's foot contacts");
    out[foot].resize(snap.source.size());
    for (size_t i = 0; i < out[foot].size(); ++i)
      out[foot][i] = c[std::min(static_cast<size_t>(std::lround(std::max(0.0, snap.source[i]))), c.size() - 1)];
  }
  return out;
}

}  // namespace dg
