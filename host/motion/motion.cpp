#include "host/motion/motion.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "host/io/gltf_rig.h"
#include "host/io/model_rig.h"
#include "host/motion/figures.h"
#include "host/motion/foot_contacts.h"
#include "host/util/interrupt.h"
#include "host/util/error.h"
#include "host/util/series.h"
#include "host/util/signal.h"

namespace dg {

const std::vector<ParamDecl<MotionParams>>& MotionParams::params() {
  static const std::vector<ParamDecl<MotionParams>> table = {
      {"fps", "Hz", 5.0, 240.0, &MotionParams::fps, "frame rate every clip is resampled to"},
      {"hand-smooth", "s", 0.0, 1.0, &MotionParams::hand_smooth, "Gaussian smoothing of the hand speeds"},
      {"keyframe-radius", "s", 0.02, 2.0, &MotionParams::keyframe_radius, "a keyframe is the slowest frame within this radius"},
      {"sigma1", "s", 0.01, 2.0, &MotionParams::sigma1, "Eq. 1 time tolerance around keyframes"},
      {"sigma2", "s", 0.01, 5.0, &MotionParams::sigma2, "Eq. 2 spread of the inter-keyframe maximum speed"},
      {"stop-prominence", "h/s", 0.0, 5.0, &MotionParams::stop_prominence,
       "a keyframe's hand speed must rise this much on both sides: the stops a viewer sees as accents (mocap noise at rest rises ~0.02; at 0.15, every wiggle counted and the beat alignment's gain over shifted beats was 0.013 lower on each of three seed sets)"},
      {"stop-window", "s", 0.05, 5.0, &MotionParams::stop_window,
       "how far on each side the rise of stop-prominence is looked for (about a beat)"},
      {"stop-peak-floor", "h/s", 0.0, 10.0, &MotionParams::stop_peak_floor,
       "the hand must have moved at least this fast before it stops (a moving hand that stops)"},
      {"energy-smooth", "s", 0.0, 5.0, &MotionParams::energy_smooth,
       "Gaussian smoothing of the per-frame motion energy (mean major-joint speed) that the song's mood is matched to"},
      {"contact-height", "h", 0.0, 1.0, &MotionParams::contact_height,
       "a foot enters contact within this height above its floor (its 2nd-percentile height; 0.03 h is about 5 cm)"},
      {"release-height", "h", 0.0, 1.0, &MotionParams::release_height, "and leaves it above this (hysteresis against noise)"},
      {"contact-speed", "h/s", 0.0, 10.0, &MotionParams::contact_speed,
       "a foot enters contact below this horizontal ankle speed (a planted foot in mocap moves under 0.1 h/s)"},
      {"release-speed", "h/s", 0.0, 10.0, &MotionParams::release_speed, "and leaves it above this"},
      {"min-contact", "s", 0.0, 5.0, &MotionParams::min_contact, "contacts shorter than this are no step and are dropped"},
      {"units", "", 0, 0, &MotionParams::units, "units of the BVH files (\"\": detected from the skeleton's height)",
       {"", "m", "cm", "mm", "inch", "cmu"}},
  };
  return table;
}

uint64_t fnv1a(const void* data, size_t n, uint64_t h) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

uint64_t hash_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw input_error(path + ": cannot open");
  std::vector<char> buf(1 << 16);
  uint64_t h = 1469598103934665603ull;
  while (in) {
    in.read(buf.data(), buf.size());
    h = fnv1a(buf.data(), static_cast<size_t>(in.gcount()), h);
  }
  return h;
}

std::vector<std::string> find_bvh_files(const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  for (auto& in : inputs) {
    std::error_code ec;
    if (!fs::exists(in, ec)) throw input_error(in + ": no such file or folder");
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (auto it = fs::recursive_directory_iterator(in, fs::directory_options::skip_permission_denied, ec);
           it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) break;
        std::string ext = it->path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (it->is_regular_file(ec) && ext == ".bvh") found.push_back(it->path().string());
      }
      if (found.empty()) throw input_error(in + ": the folder holds no .bvh files");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else {
      out.push_back(in);
    }
  }
  if (out.empty()) throw input_error("no BVH input given");
  return out;
}

double standing_height(const Pose& p) {
  double lo = p[kHead].y;
  for (int k : {kLThigh, kRThigh, kLKnee, kRKnee, kLAnkle, kRAnkle, kLElbow, kRElbow, kLWrist, kRWrist}) lo = std::min(lo, p[k].y);
  return p[kHead].y - lo;
}

double median_height(std::vector<double> h) {
  if (h.empty()) return 0;
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  return h[h.size() / 2];
}

double body_height(PoseView poses) {
  // By rank: a dance's poses are not held (series.h).
  return median_of([&](const std::function<void(double)>& emit) {
    for (size_t f = 0; f < poses.size(); ++f) emit(standing_height(poses[f]));
  });
}

namespace {

// A hand's speed in the body-centre frame (Sec. II-A), m/s, smoothed: in `speed`, a vector or a
// BlockStore (a dance's), sized n.
template <class Series>
void hand_speed(PoseView poses, StridedView<BodyFrame> frames, double fps, int wrist, double smooth_frames, Series& speed) {
  const size_t n = poses.size();
  for (size_t f = 0; f < n; ++f) {
    const size_t a = f == 0 ? 0 : f - 1, b = std::min(n - 1, f + 1);
    if (a == b) continue;
    const glm::dvec3 pa = glm::transpose(frames[a].R) * (poses[a][wrist] - frames[a].t);
    const glm::dvec3 pb = glm::transpose(frames[b].R) * (poses[b][wrist] - frames[b].t);
    speed[f] = glm::length(pb - pa) * fps / double(b - a);
  }
  gaussian_smooth(speed, smooth_frames);
}

// Keyframes: the slowest frame within +-radius, not on a plateau, where a moving hand stops:
// the speed rises by the prominence within the window on both sides, and was at least the
// floor before. `strength` gets the speed each one stopped (h/s).
template <class Series>
std::vector<int> stops_of(const Series& speed, const MotionParams& p, double fps, double h, std::vector<double>& strength) {
  const int n = static_cast<int>(speed.size());
  const int radius = std::max(1, static_cast<int>(std::lround(p.keyframe_radius * fps)));
  const int window = std::max(1, static_cast<int>(std::lround(p.stop_window * fps)));
  const double unit = h > 1e-6 ? 1.0 / h : 0.0;  // m/s -> h/s
  std::vector<int> kf;
  strength.clear();
  for (int f = 0; f < n; ++f) {
    bool is_min = true, strict = false;
    for (int u = std::max(0, f - radius); u <= std::min(n - 1, f + radius) && is_min; ++u) {
      if (u == f) continue;
      if (speed[u] < speed[f] || (speed[u] == speed[f] && u < f)) is_min = false;
      if (speed[u] > speed[f]) strict = true;
    }
    if (!is_min || !strict) continue;
    const double before = *std::max_element(speed.begin() + std::max(0, f - window), speed.begin() + f + 1);
    const double after = *std::max_element(speed.begin() + f, speed.begin() + std::min(n, f + window + 1));
    const double rise_before = (before - speed[f]) * unit, rise_after = (after - speed[f]) * unit;
    if (rise_before < p.stop_prominence || rise_after < p.stop_prominence || before * unit < p.stop_peak_floor) continue;
    kf.push_back(f);
    strength.push_back(rise_before);
  }
  return kf;
}

}  // namespace

HandStops hand_stops(PoseView poses, StridedView<BodyFrame> frames, double fps, double h, const MotionParams& p) {
  HandStops s;
  for (int hand = 0; hand < 2; ++hand) {
    s.speed[hand].assign(poses.size(), 0.0);
    hand_speed(poses, frames, fps, hand == 0 ? kLWrist : kRWrist, p.hand_smooth * fps, s.speed[hand]);
    s.keyframes[hand] = stops_of(s.speed[hand], p, fps, h, s.strength[hand]);
  }
  return s;
}

std::array<std::vector<int>, 2> hand_keyframes(PoseView poses, StridedView<BodyFrame> frames, double fps, double h,
                                               const MotionParams& p, const BlockLimits& limits) {
  std::array<std::vector<int>, 2> keyframes;
  for (int hand = 0; hand < 2; ++hand) {
    BlockStore<double> speed(limits, "the dance's hand speeds");
    speed.resize(poses.size());
    hand_speed(poses, frames, fps, hand == 0 ? kLWrist : kRWrist, p.hand_smooth * fps, speed);
    std::vector<double> strength;
    keyframes[hand] = stops_of(speed, p, fps, h, strength);
  }
  return keyframes;
}

void compute_motion_features(MotionClip& c, const MotionParams& p) {
  const size_t n = c.poses.size();
  const double s1 = p.sigma1 * c.fps, s2 = p.sigma2 * c.fps;
  c.body_height = body_height(c.poses);
  c.mc_stop.assign(n, 0.0);
  c.mc_intensity.assign(n, 0.0);
  c.energy = major_joint_speed(c.poses, c.fps, c.body_height > 0 ? c.body_height : 1.0);
  gaussian_smooth(c.energy, p.energy_smooth * c.fps);
  {
    const FootContacts contacts = detect_foot_contacts(c.poses, c.fps, c.body_height, foot_contact_params(p));
    for (int foot = 0; foot < 2; ++foot) c.contacts[foot] = contacts[foot].to_vector();
  }
  {
    const auto slide = foot_slide_samples(c.poses, c.fps, c.body_height > 0 ? c.body_height : 1.0);
    c.foot_skate.assign(c.size(), 0.0);
    for (int foot = 0; foot < 2; ++foot) c.ankle_floor[foot] = floor_height(c.poses, ankle_of(foot));
    for (int foot = 0; foot < 2; ++foot)
      for (size_t f = 0; f < c.size(); ++f)
        if (slide[foot][f] > 0 && !c.contacts[foot][f]) c.foot_skate[f] += slide[foot][f];
  }
  HandStops stops = hand_stops(c.poses, c.frames, c.fps, c.body_height, p);
  for (int h = 0; h < 2; ++h) {
    c.hand_speed[h] = std::move(stops.speed[h]);
    c.keyframes[h] = std::move(stops.keyframes[h]);
    c.stop_strength[h] = std::move(stops.strength[h]);
    const std::vector<double>& speed = c.hand_speed[h];
    const std::vector<int>& kf = c.keyframes[h];
    // Eq. 1, each keyframe weighted by the strength of its stop, and Eq. 2. A frame takes the
    // keyframes within 5 sigma1 and the midpoints within 5 sigma2, in order: those of a window
    // of keyframes that moves with it (all of them, each frame, cost hours on a 3-hour dance).
    std::vector<double> vmax(kf.size(), 0.0);  // each stretch's fastest, between keyframes j and j + 1
    for (size_t j = 0; j + 1 < kf.size(); ++j) vmax[j] = *std::max_element(speed.begin() + kf[j], speed.begin() + kf[j + 1] + 1);
    const double reach = 5 * std::max(s1, s2);
    size_t first = 0;  // the first keyframe j whose next keyframe is within reach
    for (size_t f = 0; f < n; ++f) {
      while (first + 1 < kf.size() && kf[first + 1] <= double(f) - reach) ++first;
      double stop = 0, inten = 0;
      for (size_t j = first; j < kf.size() && kf[j] < double(f) + reach; ++j) {
        const double d = double(f) - kf[j];
        if (std::abs(d) < 5 * s1) stop += c.stop_strength[h][j] * std::exp(-d * d / (s1 * s1));
        if (j + 1 < kf.size()) {
          const double fc = 0.5 * (kf[j] + kf[j + 1]);
          const double e = double(f) - fc;
          if (std::abs(e) < 5 * s2) inten += vmax[j] * std::exp(-e * e / (s2 * s2));
        }
      }
      c.mc_stop[f] += stop;
      c.mc_intensity[f] += inten;
    }
  }
}

void derive_from_poses(MotionClip& c, const MotionParams& p) {
  const size_t n = c.poses.size();
  // Body frames, link directions and lengths.
  c.frames.resize(n);
  c.links.resize(n);
  std::array<std::vector<double>, kLinks> len;
  for (size_t i = 0; i < n; ++i) {
    c.frames[i] = body_frame(c.poses[i].data());
    const glm::dmat3 Rt = glm::transpose(c.frames[i].R);
    for (int l = 0; l < kLinks; ++l) {
      const glm::dvec3 d = c.poses[i][kModelLinks[l].to] - c.poses[i][kModelLinks[l].from];
      const double L = glm::length(d);
      len[l].push_back(L);
      c.links[i][l] = L > 1e-9 ? Rt * (d / L) : glm::dvec3(0, 0, 1);
    }
  }
  for (int l = 0; l < kLinks; ++l) {
    auto v = len[l];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    c.lengths[l] = v[v.size() / 2];
  }
  compute_motion_features(c, p);
}

namespace {

// An implausible skeleton is refused rather than analysed into silent garbage: every joint (and
// end site) of every frame must have a finite position, within 100 m of the root in the detected
// unit (no body is larger; offsets like 1e38 would overflow every figure after them), and the
// root within 1000 km of the origin.
void check_plausible_frame(const BvhClip& bvh, const std::vector<glm::dmat4>& world, double scale, int64_t frame) {
  const glm::dvec3 root(world[0][3]);
  auto refuse = [&](size_t j, const std::string& why) {
    throw input_error(bvh.path + ": frame " + std::to_string(frame) + ": joint " + bvh.joints[j].name + " " + why +
                      ": an implausible skeleton");
  };
  for (size_t j = 0; j < world.size(); ++j) {
    for (int end = 0; end < (bvh.joints[j].has_end_site ? 2 : 1); ++end) {
      const glm::dvec3 q = end ? glm::dvec3(world[j] * glm::dvec4(bvh.joints[j].end_offset, 1.0)) : glm::dvec3(world[j][3]);
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
        refuse(j, std::string(end ? "(its end site) " : "") + "has a non-finite position (its offsets or channels overflow)");
      const double d = glm::length(q - root) * scale;
      if (!(d <= 100)) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "lies %.3g m from the root in the detected unit, more than 100 m", d);
        refuse(j, std::string(end ? "(its end site) " : "") + buf);
      }
    }
  }
  if (!(glm::length(root) * scale <= 1e6)) refuse(0, "(the root) lies more than 1000 km from the origin");
}

}  // namespace

double rest_body_height(const BvhClip& skeleton, const SkeletonMapping& mapping) {
  std::vector<glm::dmat4> world;
  forward_kinematics(skeleton, 0, world, true);
  Pose rest;
  for (int k = 0; k < kModelJoints; ++k) rest[k] = to_world(mapping, glm::dvec3(world[mapping.joint[k]][3]));
  return body_height(std::vector<Pose>{rest});
}

MotionClip load_rig(const std::string& path, const MotionParams& p) {
  BvhClip bvh = is_gltf_path(path)           ? read_gltf_rig(path).skeleton
                : is_assimp_model_path(path) ? read_model_skeleton(path)  // FBX, DAE...
                                             : read_bvh(path);
  MotionClip c;
  c.name = std::filesystem::path(path).filename().string();
  c.path = path;
  c.mapping = map_skeleton(bvh, p.mapping, p.units);
  std::vector<glm::dmat4> world;
  forward_kinematics(bvh, 0, world, true);
  check_plausible_frame(bvh, world, c.mapping.scale, 0);
  c.body_height = rest_body_height(bvh, c.mapping);
  if (!(c.body_height > 0.05))
    throw input_error(path + ": the skeleton's rest pose has no height (its head is not above its feet)");
  bvh.motion.clear();
  bvh.frames = 0;
  c.skeleton = std::move(bvh);
  return c;
}

namespace {

// Mocap takes do not share a floor: the 15 clips of cmu_05_dance_cc put their ankles' floors
// anywhere between -0.92 and -0.99 m, so a dance that goes from one to another would sink or float
// by up to 7 cm, and its feet would be measured against the wrong floor. Each clip is moved so
// that its foot joints' floor (the lowest of the ankles' and toes' 2nd-percentile heights) is y = 0.
void stand_on_the_ground(std::vector<Pose>& poses) {
  if (poses.empty()) return;
  double floor = 1e300;
  for (int joint : {kLAnkle, kRAnkle, kLToe, kRToe}) floor = std::min(floor, floor_height(poses, joint));
  for (Pose& pose : poses)
    for (glm::dvec3& j : pose) j.y -= floor;
}

}  // namespace

MotionClip make_motion_clip(BvhClip bvh, const std::string& name, uint64_t hash, const MotionParams& p) {
  MotionClip c;
  c.name = name;
  c.path = bvh.path;
  c.content_hash = hash;
  c.mapping = map_skeleton(bvh, p.mapping, p.units);
  c.source_fps = bvh.fps();
  c.fps = p.fps;
  c.warnings = bvh.warnings;
  // Model joint positions at the source rate.
  std::vector<Pose> src(bvh.frames);
  std::vector<glm::dmat4> world;
  for (int64_t f = 0; f < bvh.frames; ++f) {
    if (f % 512 == 0) throw_if_interrupted();
    forward_kinematics(bvh, f, world);
    check_plausible_frame(bvh, world, c.mapping.scale, f);
    for (int k = 0; k < kModelJoints; ++k) src[f][k] = to_world(c.mapping, glm::dvec3(world[c.mapping.joint[k]][3]));
  }
  // Resample to p.fps by linear interpolation of positions.
  const double duration = (bvh.frames - 1) * bvh.frame_time;
  const size_t n = static_cast<size_t>(std::floor(duration * p.fps + 0.05)) + 1;  // 0.05: "0.03333 s" frame times are 30 fps
  c.poses.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double s = std::min<double>(i / p.fps / bvh.frame_time, bvh.frames - 1);
    const size_t a = static_cast<size_t>(s);
    const size_t b = std::min<size_t>(a + 1, bvh.frames - 1);
    const double w = s - a;
    for (int k = 0; k < kModelJoints; ++k) c.poses[i][k] = src[a][k] * (1 - w) + src[b][k] * w;
  }
  stand_on_the_ground(c.poses);
  bvh.motion.clear();
  bvh.motion.shrink_to_fit();
  c.skeleton = std::move(bvh);
  derive_from_poses(c, p);
  return c;
}

MotionClip load_motion_clip(const std::string& path, const MotionParams& p) {
  BvhClip bvh = read_bvh(path);
  if (bvh.frames < 2) throw input_error(path + ": a clip needs at least two frames");
  return make_motion_clip(std::move(bvh), std::filesystem::path(path).filename().string(), hash_file(path), p);
}

}  // namespace dg
